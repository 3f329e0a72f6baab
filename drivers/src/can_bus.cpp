#include "balancer/drivers/can_bus.hpp"

namespace balancer {

void decode_error_frame(const can_frame& f, CanErrorState& s) noexcept {
  const canid_t cls = f.can_id & CAN_ERR_MASK;
  ++s.error_frames;
  if (cls & CAN_ERR_TX_TIMEOUT) ++s.tx_timeouts;
  if (cls & CAN_ERR_LOSTARB) ++s.lost_arbitration;
  if (cls & CAN_ERR_PROT) ++s.protocol_violations;
  if (cls & CAN_ERR_ACK) ++s.no_ack;
  if (cls & CAN_ERR_CRTL) {
    ++s.controller_problems;
    const std::uint8_t d = f.data[1];
    if (d & CAN_ERR_CRTL_RX_OVERFLOW) ++s.rx_overflows;
    if (d & CAN_ERR_CRTL_TX_OVERFLOW) ++s.tx_overflows;
    if (d & (CAN_ERR_CRTL_RX_WARNING | CAN_ERR_CRTL_TX_WARNING))
      s.level = CanErrorState::Level::kWarning;
    if (d & (CAN_ERR_CRTL_RX_PASSIVE | CAN_ERR_CRTL_TX_PASSIVE))
      s.level = CanErrorState::Level::kPassive;
    if (d & CAN_ERR_CRTL_ACTIVE) s.level = CanErrorState::Level::kActive;
  }
  if (cls & CAN_ERR_BUSOFF) {
    ++s.bus_off;
    s.level = CanErrorState::Level::kBusOff;
  }
  if (cls & CAN_ERR_RESTARTED) {
    ++s.restarts;
    s.level = CanErrorState::Level::kActive;
  }
  if (cls & CAN_ERR_CNT) {
    s.tx_error_counter = f.data[6];
    s.rx_error_counter = f.data[7];
  }
}

const char* to_string(CanErrorState::Level l) noexcept {
  switch (l) {
    case CanErrorState::Level::kActive:
      return "error-active";
    case CanErrorState::Level::kWarning:
      return "error-warning";
    case CanErrorState::Level::kPassive:
      return "error-passive";
    case CanErrorState::Level::kBusOff:
      return "bus-off";
  }
  return "?";
}

bool passes_filters(const can_frame& f, std::span<const can_filter> filters,
                    can_err_mask_t error_mask) noexcept {
  // As net/can/af_can.c registers a filter (can_rcv_list_find) and applies it (can_rcv_filter).
  constexpr canid_t kEffRtr = CAN_EFF_FLAG | CAN_RTR_FLAG;
  const bool error = (f.can_id & CAN_ERR_FLAG) != 0;
  if (error && (f.can_id & CAN_ERR_MASK & error_mask) != 0) return true;  // CAN_RAW_ERR_FILTER
  for (const can_filter& k : filters) {
    canid_t mask = k.can_mask;
    if (mask & CAN_ERR_FLAG) {  // an error-class filter: error frames of those classes only
      if (error && (f.can_id & mask & CAN_ERR_MASK) != 0) return true;
      continue;
    }
    if (error) continue;  // error frames never pass a data filter
    if ((mask & CAN_EFF_FLAG) && !(k.can_id & CAN_EFF_FLAG)) mask &= CAN_SFF_MASK | kEffRtr;
    const bool match = (f.can_id & mask) == (k.can_id & mask);
    if (match != ((k.can_id & CAN_INV_FILTER) != 0)) return true;
  }
  return false;
}

}  // namespace balancer
