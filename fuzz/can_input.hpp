#pragma once
// The CAN targets' input: one byte that names the device under test (a VESC's controller id, the
// IMU's source address), then frames as raw struct can_frame, 16 bytes each, exactly as read(2)
// returns them from a CAN_RAW socket. Every field is the fuzzer's, the flags and a length
// above 8 included: a socket hands the driver whatever the kernel or a peer put there.

#include <linux/can.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

namespace balancer::fuzz {

struct CanInput {
  std::uint8_t device_id = 0;
  std::vector<can_frame> frames;
};

inline CanInput parse_can_input(const std::uint8_t* data, std::size_t size) {
  CanInput in;
  if (size == 0) return in;
  in.device_id = data[0];
  for (std::size_t at = 1; at + sizeof(can_frame) <= size; at += sizeof(can_frame)) {
    can_frame f;
    std::memcpy(&f, data + at, sizeof f);
    in.frames.push_back(f);
  }
  return in;
}

/// The eight data bytes as a double: any bit pattern (NaN, infinities, subnormals, huge), for
/// feeding the encoders values no simulator would compute.
inline double data_as_double(const can_frame& f) {
  double x;
  static_assert(sizeof x == sizeof f.data);
  std::memcpy(&x, f.data, sizeof x);
  return x;
}

}  // namespace balancer::fuzz
