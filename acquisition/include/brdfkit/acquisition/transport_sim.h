// transport_sim.h — the in-process transport: hands every transfer to a UsbDeviceModel, with
// the same error mapping as the libusb transport, and lets the model's virtual clock run up to
// each deadline (so waiting costs no wall time).
#pragma once
#include <brdfkit/acquisition/transport.h>
#include <brdfkit/acquisition/usb_device_model.h>

#include <memory>

namespace brdfkit {

// Errors: NotConnected if the model is unplugged.
[[nodiscard]] Result<std::unique_ptr<Transport>> open_simulated_transport(std::shared_ptr<UsbDeviceModel> model);

}  // namespace brdfkit
