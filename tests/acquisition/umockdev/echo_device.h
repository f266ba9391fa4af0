// echo_device.h — a tiny test-only USB device: what arrives on bulk OUT 0x01 comes back on
// bulk IN 0x81, one transfer per message. It exists to test the libusb transport and the
// umockdev bridge on their own before the real instruments run over them. Faults are set by the
// test between transfers: halt an endpoint (stall until clear_halt), go silent (swallow
// messages), unplug. Vendor control requests: IN 0x01 returns "echo-ctl" + the wValue byte;
// OUT 0x02 stores its data, read back by IN 0x03.
#pragma once
#include <brdfkit/acquisition/usb_device_model.h>

#include <deque>
#include <mutex>
#include <set>

namespace brdfkit::test {

class EchoDevice final : public UsbDeviceModel {
  public:
    explicit EchoDevice(std::string serial = "ECHO-0001") {
        d_.vendor_id = 0x1209;
        d_.product_id = 0x0001;  // pid.codes test PID
        d_.bcd_device = 0x0102;
        d_.device_class = 0xFF;
        d_.manufacturer = "brdfkit tests";
        d_.product = "Echo device";
        d_.serial = std::move(serial);
        // Interrupt endpoint with a small packet size, so max_packet_size() is seen to come
        // from the descriptors rather than a default.
        d_.interfaces.push_back({0, 0xFF, 0x00, 0x00, {{0x01, 2, 512}, {0x81, 2, 512}, {0x83, 3, 16}}});
    }

    const UsbDescriptors& descriptors() const override { return d_; }

    UsbTransferStatus bulk_out(uint8_t endpoint, std::span<const uint8_t> data) override {
        std::lock_guard<std::mutex> lock(m_);
        if (!connected_) return UsbTransferStatus::NoDevice;
        if (halted_.count(endpoint)) return UsbTransferStatus::Stall;
        ++out_transfers_;
        if (!silent_) queue_.emplace_back(data.begin(), data.end());
        return UsbTransferStatus::Ok;
    }

    UsbTransferStatus bulk_in(uint8_t endpoint, size_t max_length, double deadline_s,
                              std::vector<uint8_t>& data) override {
        std::lock_guard<std::mutex> lock(m_);
        if (!connected_) return UsbTransferStatus::NoDevice;
        if (halted_.count(endpoint)) return UsbTransferStatus::Stall;
        if (endpoint != 0x81 || queue_.empty()) return UsbTransferStatus::NotReady;
        last_deadline_s_ = deadline_s;
        std::vector<uint8_t>& front = queue_.front();
        // A message longer than the host's buffer: the host gets what fits, the rest next
        // time (a well-behaved device sends in max-packet units; the bridge reports overflow
        // if a model ever sends more than asked).
        const size_t n = std::min(max_length, front.size());
        data.assign(front.begin(), front.begin() + static_cast<std::ptrdiff_t>(n));
        front.erase(front.begin(), front.begin() + static_cast<std::ptrdiff_t>(n));
        if (front.empty()) queue_.pop_front();
        return UsbTransferStatus::Ok;
    }

    UsbTransferStatus control(uint8_t request_type, uint8_t request, uint16_t value, uint16_t, size_t max_length,
                              std::vector<uint8_t>& data) override {
        std::lock_guard<std::mutex> lock(m_);
        if (!connected_) return UsbTransferStatus::NoDevice;
        if (request_type == 0xC0 && request == 0x01) {
            const std::string s = "echo-ctl";
            data.assign(s.begin(), s.end());
            data.push_back(static_cast<uint8_t>(value & 0xff));
            if (data.size() > max_length) data.resize(max_length);
            return UsbTransferStatus::Ok;
        }
        if (request_type == 0x40 && request == 0x02) {
            stored_ = data;
            return UsbTransferStatus::Ok;
        }
        if (request_type == 0xC0 && request == 0x03) {
            data = stored_;
            if (data.size() > max_length) data.resize(max_length);
            return UsbTransferStatus::Ok;
        }
        return UsbTransferStatus::Stall;  // unknown request: a protocol stall
    }

    UsbTransferStatus clear_halt(uint8_t endpoint) override {
        std::lock_guard<std::mutex> lock(m_);
        if (!connected_) return UsbTransferStatus::NoDevice;
        ++clear_halts_;
        halted_.erase(endpoint);
        return UsbTransferStatus::Ok;
    }

    bool connected() const override {
        std::lock_guard<std::mutex> lock(m_);
        return connected_;
    }
    VirtualClock& clock() override { return clock_; }

    // --- fault controls, used by the tests between transfers
    void halt(uint8_t endpoint) {
        std::lock_guard<std::mutex> lock(m_);
        halted_.insert(endpoint);
    }
    void set_silent(bool silent) {
        std::lock_guard<std::mutex> lock(m_);
        silent_ = silent;
    }
    // Unplugging loses the device's state, as a power cycle does.
    void set_connected(bool c) {
        std::lock_guard<std::mutex> lock(m_);
        connected_ = c;
        queue_.clear();
    }
    int clear_halts() const {
        std::lock_guard<std::mutex> lock(m_);
        return clear_halts_;
    }
    int out_transfers() const {
        std::lock_guard<std::mutex> lock(m_);
        return out_transfers_;
    }
    double last_deadline_s() const {
        std::lock_guard<std::mutex> lock(m_);
        return last_deadline_s_;
    }

  private:
    UsbDescriptors d_;
    mutable std::mutex m_;
    std::deque<std::vector<uint8_t>> queue_;
    std::set<uint8_t> halted_;
    std::vector<uint8_t> stored_;
    bool silent_ = false, connected_ = true;
    int clear_halts_ = 0, out_transfers_ = 0;
    double last_deadline_s_ = 0;
    VirtualClock clock_;
};

}  // namespace brdfkit::test
