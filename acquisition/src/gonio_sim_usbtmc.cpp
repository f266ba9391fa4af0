// gonio_sim_usbtmc.cpp — the simulated gonio's USBTMC device side (gonio_sim.h, docs/gonio.md):
// strict parsing of the host's bulk-OUT headers, replies framed as DEV_DEP_MSG_IN and sent in
// max-packet-size packets, the class requests (aborts, clear, capabilities), and the faults a
// transfer can meet (stalls, NAKs, an unplug, damaged replies).
#include <brdfkit/acquisition/gonio_sim.h>

#include "gonio_sim_internal.h"
#include "usbtmc_protocol.h"

#include <algorithm>
#include <cstdio>
#include <random>

namespace brdfkit {

namespace tmc = internal::usbtmc;
using internal::gonio_sim::kBulkIn;
using internal::gonio_sim::kBulkOut;
using internal::gonio_sim::kInterruptIn;
using internal::gonio_sim::kMaxPacket;

namespace {

constexpr size_t kMaxCommandBytes = 4096;  // longest SCPI command line accepted (-223 beyond)
constexpr size_t kMaxOutMessage = 65536;   // largest DEV_DEP_MSG_OUT TransferSize accepted

}  // namespace

UsbTransferStatus GonioSimulator::handle_out_bytes(std::span<const uint8_t> data) {
    out_buffer_.insert(out_buffer_.end(), data.begin(), data.end());
    auto halt = [&](std::string why) {
        violation(std::move(why));
        halted_out_ = true;  // USBTMC: an invalid Bulk-OUT header halts the endpoint
        out_buffer_.clear();
        return UsbTransferStatus::Stall;
    };
    while (out_buffer_.size() >= tmc::kHeaderSize) {
        auto h = tmc::decode_header(out_buffer_);
        if (!h) return halt(h.error().message);
        const uint8_t* b = out_buffer_.data();
        if (h->msg_id == tmc::kDevDepMsgOut) {
            if (h->transfer_size == 0 || h->transfer_size > kMaxOutMessage)
                return halt("DEV_DEP_MSG_OUT TransferSize " + std::to_string(h->transfer_size) + " out of range");
            if ((h->attributes & ~tmc::kAttrEom) != 0 || b[9] != 0 || b[10] != 0 || b[11] != 0)
                violation("DEV_DEP_MSG_OUT reserved bits/bytes not zero: " + tmc::hex_bytes(out_buffer_));
            const size_t total = tmc::kHeaderSize + tmc::padded_size(h->transfer_size);
            if (out_buffer_.size() < total) break;  // the rest comes in the next transfer
            for (size_t i = tmc::kHeaderSize + h->transfer_size; i < total; ++i)
                if (b[i] != 0) violation("DEV_DEP_MSG_OUT alignment byte " + std::to_string(i) + " is not zero");
            if (h->tag == last_out_tag_) violation("bTag " + std::to_string(h->tag) + " repeats the previous one");
            last_out_tag_ = h->tag;
            if (command_buffer_.size() + h->transfer_size > kMaxCommandBytes) {
                push_error(-223, "Too much data;command longer than " + std::to_string(kMaxCommandBytes) + " bytes");
                command_buffer_.clear();
            } else {
                command_buffer_.append(reinterpret_cast<const char*>(b + tmc::kHeaderSize), h->transfer_size);
                if (h->eom()) {
                    const std::string cmd = std::move(command_buffer_);
                    command_buffer_.clear();
                    execute(cmd);
                }
            }
            out_buffer_.erase(out_buffer_.begin(), out_buffer_.begin() + std::ptrdiff_t(total));
        } else if (h->msg_id == tmc::kRequestDevDepMsgIn) {
            if (h->transfer_size == 0) return halt("REQUEST_DEV_DEP_MSG_IN with TransferSize 0");
            if ((h->attributes & ~tmc::kAttrTermCharEnabled) != 0 || b[10] != 0 || b[11] != 0 ||
                (!(h->attributes & tmc::kAttrTermCharEnabled) && b[9] != 0))
                violation("REQUEST_DEV_DEP_MSG_IN reserved bits/bytes not zero: " + tmc::hex_bytes(out_buffer_));
            if (h->tag == last_out_tag_) violation("bTag " + std::to_string(h->tag) + " repeats the previous one");
            last_out_tag_ = h->tag;
            InRequest r;
            r.tag = h->tag;
            r.max_size = h->transfer_size;
            r.term_char_enabled = (h->attributes & tmc::kAttrTermCharEnabled) != 0;
            r.term_char = h->term_char;
            in_request_ = r;
            tx_.clear();  // a new request supersedes a reply the host stopped reading
            tx_sent_ = 0;
            out_buffer_.erase(out_buffer_.begin(), out_buffer_.begin() + tmc::kHeaderSize);
        } else {
            return halt("unknown MsgID " + std::to_string(h->msg_id));
        }
    }
    if (out_buffer_.size() > kMaxOutMessage + tmc::kHeaderSize + 4) return halt("bulk-OUT message too long");
    return UsbTransferStatus::Ok;
}

UsbTransferStatus GonioSimulator::bulk_out(uint8_t endpoint, std::span<const uint8_t> data) {
    std::lock_guard lock(mutex_);
    update(clock_->now_s());
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::BulkOut;
    rec.endpoint = endpoint;
    rec.data.assign(data.begin(), data.end());
    auto finish = [&](UsbTransferStatus s) {
        rec.status = s;
        log(std::move(rec));
        return s;
    };
    if (!connected_) return finish(UsbTransferStatus::NoDevice);
    if (endpoint != kBulkOut) {
        violation("bulk OUT to endpoint " + std::to_string(endpoint));
        return finish(UsbTransferStatus::Stall);
    }
    if (halted_out_) return finish(UsbTransferStatus::Stall);
    if (nak_out_) return finish(UsbTransferStatus::NotReady);  // still NAKing until aborted
    if (faults_.fire(SimFault::StallOut)) {
        halted_out_ = true;
        out_buffer_.clear();
        return finish(UsbTransferStatus::Stall);
    }
    const bool silent = faults_.fire(SimFault::Silent);
    if (silent && out_buffer_.empty() && data.size() >= tmc::kHeaderSize && data[0] == tmc::kDevDepMsgOut) {
        // The device takes the header into its FIFO and then stops accepting packets.
        nak_out_ = true;
        nak_out_tag_ = data[1];
        return finish(UsbTransferStatus::NotReady);
    }
    const UsbTransferStatus s = handle_out_bytes(data);
    if (silent && s == UsbTransferStatus::Ok && in_request_ && data.size() >= 1 && data[0] == tmc::kRequestDevDepMsgIn)
        in_request_->silent = true;
    return finish(s);
}

UsbTransferStatus GonioSimulator::frame_reply(double deadline_s) {
    InRequest& req = *in_request_;
    if (req.silent || output_.empty()) return UsbTransferStatus::NotReady;
    if (output_.front().ready_s > deadline_s) return UsbTransferStatus::NotReady;  // *OPC? still waiting
    clock_->advance_to(output_.front().ready_s);
    update(clock_->now_s());
    if (faults_.fire(SimFault::StallIn)) {
        halted_in_ = true;  // the reply stays queued; clear_halt forgets the request
        return UsbTransferStatus::Stall;
    }
    Response& r = output_.front();
    size_t take = std::min<size_t>(r.text.size(), req.max_size);
    if (req.term_char_enabled) {
        const size_t p = r.text.find(char(req.term_char));
        if (p != std::string::npos && p + 1 < take) take = p + 1;  // the transfer ends at TermChar
    }
    std::vector<uint8_t> payload(r.text.begin(), r.text.begin() + std::ptrdiff_t(take));
    const bool eom = take == r.text.size() && !options_.omit_eom;
    if (take == r.text.size()) {
        output_.pop_front();
        front_partial_ = false;
    } else {
        r.text.erase(0, take);
        front_partial_ = true;
    }

    uint8_t tag = req.tag;
    bool header = true;
    size_t send = payload.size();
    if (faults_.fire(SimFault::WrongTag)) tag = tmc::next_tag(tag);
    if (faults_.fire(SimFault::MissingHeader)) header = false;
    if (faults_.fire(SimFault::ShortRead)) send = payload.size() / 2;  // header claims more than follows
    if (faults_.fire(SimFault::GarbledReply)) {
        std::uniform_int_distribution<size_t> pick(0, payload.size() - 1);
        payload[pick(rng_)] ^= 0x80;
        for (uint8_t& c : payload)
            if (std::uniform_real_distribution<double>(0, 1)(rng_) < 0.2) c ^= 0x80;
    }
    tx_.clear();
    if (header) {
        tx_.resize(tmc::kHeaderSize);
        tmc::encode_dev_dep_msg_in_header(tx_.data(), tag, uint32_t(payload.size()), eom);
    }
    tx_.insert(tx_.end(), payload.begin(), payload.begin() + std::ptrdiff_t(send));
    if (send == payload.size()) tx_.resize(tmc::padded_size(tx_.size()), 0);
    tx_sent_ = 0;
    return UsbTransferStatus::Ok;
}

UsbTransferStatus GonioSimulator::bulk_in(uint8_t endpoint, size_t max_length, double deadline_s,
                                          std::vector<uint8_t>& data) {
    std::lock_guard lock(mutex_);
    update(clock_->now_s());
    data.clear();
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::BulkIn;
    rec.endpoint = endpoint;
    rec.max_length = max_length;
    auto finish = [&](UsbTransferStatus s) {
        rec.status = s;
        if (s == UsbTransferStatus::Ok) rec.data = data;
        log(std::move(rec));
        return s;
    };
    if (!connected_) return finish(UsbTransferStatus::NoDevice);
    if (endpoint == kInterruptIn) return finish(UsbTransferStatus::NotReady);  // no SRQs raised
    if (endpoint != kBulkIn) {
        violation("bulk IN from endpoint " + std::to_string(endpoint));
        return finish(UsbTransferStatus::Stall);
    }
    if (faults_.fire(SimFault::Unplug)) {
        connected_ = false;
        return finish(UsbTransferStatus::NoDevice);
    }
    if (halted_in_) return finish(UsbTransferStatus::Stall);
    if (abort_in_zlp_) {
        abort_in_zlp_ = false;  // the short packet that ends an aborted transfer
        rec.packets = {0};
        return finish(UsbTransferStatus::Ok);
    }
    if (tx_.empty()) {
        if (!in_request_) return finish(UsbTransferStatus::NotReady);  // nothing asked: NAK
        const UsbTransferStatus s = frame_reply(deadline_s);
        if (s != UsbTransferStatus::Ok) return finish(s);
    }
    size_t cap = max_length;
    if (options_.max_transfer_bytes > 0) cap = std::min(cap, options_.max_transfer_bytes);
    const size_t remaining = tx_.size() - tx_sent_;
    const size_t n = std::min(remaining, cap);
    data.assign(tx_.begin() + std::ptrdiff_t(tx_sent_), tx_.begin() + std::ptrdiff_t(tx_sent_ + n));
    for (size_t left = n; left > 0; left -= std::min(left, kMaxPacket)) rec.packets.push_back(std::min(left, kMaxPacket));
    // A transfer that ends exactly on a packet boundary before the host's buffer is full is
    // terminated by a zero-length packet.
    if (n == remaining && n % kMaxPacket == 0 && n < max_length) rec.packets.push_back(0);
    tx_sent_ += n;
    if (tx_sent_ >= tx_.size()) {
        tx_.clear();
        tx_sent_ = 0;
        in_request_.reset();
    }
    return finish(UsbTransferStatus::Ok);
}

// The USBTMC class requests, one handler each; every handler runs with the simulator's mutex held
// and writes the request's answer into `data`.
struct GonioSimulator::ClassRequest {
    GonioSimulator& g;
    uint8_t tag;  // wValue's low byte: the bTag of the transfer to abort
    std::vector<uint8_t>& data;

    struct Kind {
        uint8_t request;
        uint8_t request_type;  // bmRequestType, index and wLength the host must use
        uint16_t index;
        size_t length;
        void (ClassRequest::*handle)();
    };
    static const Kind* find(uint8_t request);

    void initiate_abort_bulk_in() {
        if (!g.in_request_ && g.tx_.empty()) {
            data = {tmc::kStatusFailed, 0};  // nothing in progress: nothing to abort
        } else if (!g.in_request_ || g.in_request_->tag != tag) {
            data = {tmc::kStatusTransferNotInProgress, g.in_request_ ? g.in_request_->tag : uint8_t(0)};
        } else {
            g.abort_in_bytes_ = uint32_t(g.tx_sent_);
            // The reply this request awaited (or what is left of it) goes.
            if (!g.output_.empty() && (g.tx_.empty() || g.front_partial_)) g.output_.pop_front();
            g.front_partial_ = false;
            g.tx_.clear();
            g.tx_sent_ = 0;
            g.in_request_.reset();
            g.abort_in_zlp_ = true;
            g.abort_in_active_ = true;
            g.abort_in_checks_ = g.options_.abort_pending_checks;
            data = {tmc::kStatusSuccess, tag};
        }
    }
    void check_abort_bulk_in_status() {
        data.assign(8, 0);
        if (g.abort_in_active_ && g.abort_in_zlp_) {
            data[0] = tmc::kStatusPending;
            data[1] = tmc::kAbortBulkInFifoHasData;  // the host must read the short packet
        } else if (g.abort_in_active_ && g.abort_in_checks_ > 0) {
            --g.abort_in_checks_;
            data[0] = tmc::kStatusPending;
        } else {
            data[0] = tmc::kStatusSuccess;
            tmc::put_u32(data.data() + 4, g.abort_in_bytes_);
            g.abort_in_active_ = false;
        }
    }
    void initiate_abort_bulk_out() {
        const bool partial = g.nak_out_ || !g.out_buffer_.empty();
        const int partial_tag = g.nak_out_ ? g.nak_out_tag_ : (g.out_buffer_.size() > 1 ? g.out_buffer_[1] : -1);
        if (partial && partial_tag == tag) {
            g.nak_out_ = false;
            g.out_buffer_.clear();
            g.command_buffer_.clear();
            g.abort_out_active_ = true;
            g.abort_out_checks_ = g.options_.abort_pending_checks;
            data = {tmc::kStatusSuccess, tag};
        } else {
            data = {partial ? tmc::kStatusTransferNotInProgress : tmc::kStatusFailed, 0};
        }
    }
    void check_abort_bulk_out_status() {
        data.assign(8, 0);
        if (g.abort_out_active_ && g.abort_out_checks_ > 0) {
            --g.abort_out_checks_;
            data[0] = tmc::kStatusPending;
        } else {
            data[0] = tmc::kStatusSuccess;
            g.abort_out_active_ = false;
        }
    }
    void initiate_clear() {
        g.out_buffer_.clear();
        g.command_buffer_.clear();
        g.nak_out_ = false;
        g.in_request_.reset();
        g.tx_.clear();
        g.tx_sent_ = 0;
        g.output_.clear();
        g.front_partial_ = false;
        data = {tmc::kStatusSuccess};
    }
    // The clear completes at once: nothing is left to finish.
    void check_clear_status() { data = {tmc::kStatusSuccess, 0}; }
    void get_capabilities() {
        data.assign(tmc::kGetCapabilitiesLength, 0);
        data[0] = tmc::kStatusSuccess;
        data[2] = 0x00;  // bcdUSBTMC 1.00
        data[3] = 0x01;
        data[4] = 0x00;  // interface: not talk-only, not listen-only, no indicator pulse
        data[5] = tmc::kCapTermChar;
        data[12] = 0x00;  // bcdUSB488 1.00
        data[13] = 0x01;
    }
};

const GonioSimulator::ClassRequest::Kind* GonioSimulator::ClassRequest::find(uint8_t request) {
    using R = ClassRequest;
    static constexpr Kind kKinds[] = {
        {tmc::kInitiateAbortBulkIn, tmc::kRequestTypeEndpoint, kBulkIn, tmc::kInitiateAbortLength,
         &R::initiate_abort_bulk_in},
        {tmc::kCheckAbortBulkInStatus, tmc::kRequestTypeEndpoint, kBulkIn, tmc::kCheckAbortLength,
         &R::check_abort_bulk_in_status},
        {tmc::kInitiateAbortBulkOut, tmc::kRequestTypeEndpoint, kBulkOut, tmc::kInitiateAbortLength,
         &R::initiate_abort_bulk_out},
        {tmc::kCheckAbortBulkOutStatus, tmc::kRequestTypeEndpoint, kBulkOut, tmc::kCheckAbortLength,
         &R::check_abort_bulk_out_status},
        {tmc::kInitiateClear, tmc::kRequestTypeInterface, 0, tmc::kInitiateClearLength, &R::initiate_clear},
        {tmc::kCheckClearStatus, tmc::kRequestTypeInterface, 0, tmc::kCheckClearLength, &R::check_clear_status},
        {tmc::kGetCapabilities, tmc::kRequestTypeInterface, 0, tmc::kGetCapabilitiesLength, &R::get_capabilities},
    };
    for (const Kind& k : kKinds)
        if (k.request == request) return &k;
    return nullptr;
}

UsbTransferStatus GonioSimulator::control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t index,
                                          size_t max_length, std::vector<uint8_t>& data) {
    std::lock_guard lock(mutex_);
    update(clock_->now_s());
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::Control;
    rec.request_type = request_type;
    rec.request = request;
    rec.value = value;
    rec.index = index;
    rec.max_length = max_length;
    auto finish = [&](UsbTransferStatus s) {
        rec.status = s;
        rec.data = data;
        log(std::move(rec));
        return s;
    };
    if (!connected_) return finish(UsbTransferStatus::NoDevice);
    data.clear();
    const ClassRequest::Kind* kind = ClassRequest::find(request);
    if (!kind) {
        char buf[96];
        std::snprintf(buf, sizeof buf, "unsupported control request 0x%02x/0x%02x", request_type, request);
        violation(buf);
        return finish(UsbTransferStatus::Stall);
    }
    if (request_type != kind->request_type || index != kind->index || max_length != kind->length) {
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "class request %u: bmRequestType 0x%02x wIndex 0x%04x wLength %zu, expected 0x%02x 0x%04x %zu",
                      request, request_type, index, max_length, kind->request_type, kind->index, kind->length);
        violation(buf);
        return finish(UsbTransferStatus::Stall);
    }
    ClassRequest handler{*this, uint8_t(value & 0xFF), data};
    (handler.*kind->handle)();
    return finish(UsbTransferStatus::Ok);
}

UsbTransferStatus GonioSimulator::clear_halt(uint8_t endpoint) {
    std::lock_guard lock(mutex_);
    UsbTransferRecord rec;
    rec.kind = UsbTransferRecord::Kind::ClearHalt;
    rec.endpoint = endpoint;
    UsbTransferStatus s = UsbTransferStatus::Ok;
    if (!connected_) {
        s = UsbTransferStatus::NoDevice;
    } else if (endpoint == kBulkOut) {
        halted_out_ = false;
        nak_out_ = false;
        out_buffer_.clear();
    } else if (endpoint == kBulkIn) {
        // Resets the data toggle and ends the transfer in progress; a reply not yet framed stays
        // queued for the next REQUEST_DEV_DEP_MSG_IN.
        halted_in_ = false;
        in_request_.reset();
        tx_.clear();
        tx_sent_ = 0;
    } else if (endpoint != kInterruptIn) {
        s = UsbTransferStatus::Stall;
    }
    rec.status = s;
    log(std::move(rec));
    return s;
}

}  // namespace brdfkit
