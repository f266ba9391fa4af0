#include <brdfkit/acquisition/transport_sim.h>
#include <brdfkit/core/text.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <optional>

namespace brdfkit {

namespace {

class SimulatedTransport final : public Transport {
  public:
    explicit SimulatedTransport(std::shared_ptr<UsbDeviceModel> model) : model_(std::move(model)) {
        const UsbDescriptors& d = model_->descriptors();
        info_.vendor_id = d.vendor_id;
        info_.product_id = d.product_id;
        info_.serial = d.serial;
        info_.manufacturer = d.manufacturer;
        info_.product = d.product;
    }

    Result<void> bulk_out(uint8_t endpoint, std::span<const uint8_t> data, int) override {
        if (auto e = check_open()) return *e;
        return map(model_->bulk_out(endpoint, data), endpoint, "bulk OUT");
    }

    Result<size_t> bulk_in(uint8_t endpoint, std::span<uint8_t> buffer, int timeout_ms) override {
        if (auto e = check_open()) return *e;
        VirtualClock& clock = model_->clock();
        const double deadline = clock.now_s() + std::max(0, timeout_ms) * 1e-3;
        scratch_.clear();
        const UsbTransferStatus status = model_->bulk_in(endpoint, buffer.size(), deadline, scratch_);
        if (status == UsbTransferStatus::NotReady) {
            clock.advance_to(deadline);
            return unexpected(ErrorCode::Timeout, describe() + ": no data on endpoint " + hex(endpoint, 2) + " within " +
                                                      std::to_string(timeout_ms) + " ms");
        }
        if (auto r = map(status, endpoint, "bulk IN"); !r) return r.error();
        if (scratch_.size() > buffer.size())
            return unexpected(ErrorCode::Transfer, describe() + ": overflow on endpoint " + hex(endpoint, 2));
        std::memcpy(buffer.data(), scratch_.data(), scratch_.size());
        return scratch_.size();
    }

    Result<size_t> control(const ControlSetup& setup, std::span<uint8_t> data, int) override {
        if (auto e = check_open()) return *e;
        const bool in = (setup.request_type & 0x80) != 0;
        scratch_.assign(data.begin(), data.end());
        if (in) scratch_.clear();
        const UsbTransferStatus status =
            model_->control(setup.request_type, setup.request, setup.value, setup.index, data.size(), scratch_);
        if (auto r = map(status, 0, "control"); !r) return r.error();
        if (!in) return data.size();
        const size_t n = std::min(scratch_.size(), data.size());
        std::memcpy(data.data(), scratch_.data(), n);
        return n;
    }

    Result<void> clear_halt(uint8_t endpoint) override {
        if (auto e = check_open()) return *e;
        return map(model_->clear_halt(endpoint), endpoint, "clear halt");
    }

    size_t max_packet_size(uint8_t endpoint) const override {
        for (const UsbInterfaceDescriptor& i : model_->descriptors().interfaces)
            for (const UsbEndpointDescriptor& e : i.endpoints)
                if (e.address == endpoint) return e.max_packet_size;
        return 512;
    }

    void close() override { closed_ = true; }
    const UsbDeviceInfo& info() const override { return info_; }
    std::string describe() const override {
        return "sim " + usb_id_string(info_.vendor_id, info_.product_id) +
               (info_.serial.empty() ? "" : " serial " + info_.serial);
    }

  private:
    std::optional<Error> check_open() const {
        if (closed_) return Error{ErrorCode::NotConnected, describe() + ": transport is closed"};
        if (!model_->connected()) return Error{ErrorCode::NotConnected, describe() + ": device unplugged"};
        return std::nullopt;
    }
    Result<void> map(UsbTransferStatus status, uint8_t endpoint, const char* what) const {
        switch (status) {
            case UsbTransferStatus::Ok: return {};
            case UsbTransferStatus::NotReady:
                return unexpected(ErrorCode::Timeout, describe() + ": " + what + " on " + hex(endpoint, 2) + " timed out");
            case UsbTransferStatus::Stall:
                return unexpected(ErrorCode::Transfer, describe() + ": " + what + " on endpoint " + hex(endpoint, 2) +
                                                           " stalled (clear the halt and retry)");
            case UsbTransferStatus::NoDevice:
                return unexpected(ErrorCode::NotConnected, describe() + ": device unplugged during " + what);
        }
        return unexpected(ErrorCode::Transfer, describe() + ": unknown transfer status");
    }

    std::shared_ptr<UsbDeviceModel> model_;
    UsbDeviceInfo info_;
    std::vector<uint8_t> scratch_;
    bool closed_ = false;
};

}  // namespace

Result<std::unique_ptr<Transport>> open_simulated_transport(std::shared_ptr<UsbDeviceModel> model) {
    if (!model) return unexpected(ErrorCode::InvalidArgument, "no simulated device given");
    if (!model->connected()) {
        return unexpected(ErrorCode::NotFound,
                          "sim " + usb_id_string(model->descriptors().vendor_id, model->descriptors().product_id) +
                              ": simulated device is unplugged");
    }
    return std::unique_ptr<Transport>(new SimulatedTransport(std::move(model)));
}

}  // namespace brdfkit
