#include "balancer/lab/replay.hpp"

#include <algorithm>
#include <cstring>
#include <memory>
#include <span>
#include <stdexcept>

#include "balancer/drivers/as5047p.hpp"
#include "balancer/drivers/can_bus.hpp"
#include "balancer/drivers/spi_device.hpp"
#include "balancer/rt/loop/control_loop.hpp"
#include "balancer/rt/rig/rig.hpp"

namespace balancer {
namespace {

using Entries = std::span<const RecordEntry>;

bool same_frame(const can_frame& a, const can_frame& b) {
  return a.can_id == b.can_id && a.len == b.len && std::memcmp(a.data, b.data, a.len) == 0;
}

// The bus as one entry point of the recording saw it: each receive() gets the frames of the
// recorded call in its place, each now_ns() the recorded value in its place (the last one
// after), and the link and error level follow the recorded calls. What is sent is kept.
class ReplayBus final : public CanBus {
 public:
  explicit ReplayBus(double bitrate_bps) : load_(bitrate_bps) {}

  void begin(Entries group) {
    calls_.clear();
    frames_.clear();
    nows_.clear();
    recorded_sends_.clear();
    sent_.clear();
    call_ = now_ = send_ = 0;
    std::size_t first = 0;
    for (const RecordEntry& e : group) {
      switch (e.kind) {
        case RecordKind::kReceived:
          frames_.push_back({e.frame, e.t_ns});
          break;
        case RecordKind::kReceiveEnd:
          calls_.push_back({first, frames_.size(), e.link_up, e.level});
          first = frames_.size();
          break;
        case RecordKind::kBusNow:
          nows_.push_back(e.t_ns);
          break;
        case RecordKind::kSent:
          recorded_sends_.push_back(e);
          break;
        default:
          break;
      }
    }
    // send() is noexcept: it keeps what fits here. More than this many sends beyond the
    // recorded ones differs from the recording by its count anyway.
    sent_.reserve(recorded_sends_.size() + kSpareSends);
  }
  [[nodiscard]] const std::vector<RecordEntry>& recorded_sends() const { return recorded_sends_; }
  [[nodiscard]] const std::vector<can_frame>& sent() const { return sent_; }
  [[nodiscard]] std::int64_t last_now() const { return last_now_; }

  std::size_t receive(std::span<RxFrame> out) noexcept override {
    if (call_ >= calls_.size()) return 0;
    const Call& c = calls_[call_++];
    const std::size_t n = std::min(out.size(), c.end - c.first);
    std::copy_n(frames_.begin() + static_cast<std::ptrdiff_t>(c.first), n, out.begin());
    counters_.rx_frames += n;
    set_state(c.link_up, c.level);
    return n;
  }
  bool send(const can_frame& f) noexcept override {
    if (sent_.size() < sent_.capacity()) sent_.push_back(f);  // never reallocates
    load_.add(f);
    ++counters_.tx_frames;
    if (send_ >= recorded_sends_.size()) return true;
    const RecordEntry& e = recorded_sends_[send_++];
    set_state(e.link_up, e.level);
    return e.ok;
  }
  [[nodiscard]] std::int64_t now_ns() const noexcept override {
    if (now_ < nows_.size()) last_now_ = nows_[now_++];
    return last_now_;
  }
  [[nodiscard]] const CanCounters& counters() const noexcept override { return counters_; }
  [[nodiscard]] const CanErrorState& errors() const noexcept override { return errors_; }
  [[nodiscard]] const BusLoadMeter& load() const noexcept override { return load_; }
  [[nodiscard]] bool link_up() const noexcept override { return link_up_; }

 private:
  static constexpr std::size_t kSpareSends = 64;
  struct Call {
    std::size_t first, end;
    bool link_up;
    std::uint8_t level;
  };
  void set_state(bool link_up, std::uint8_t level) {
    link_up_ = link_up;
    errors_.level = static_cast<CanErrorState::Level>(level);
  }

  std::vector<Call> calls_;
  std::vector<RxFrame> frames_;
  std::vector<std::int64_t> nows_;
  std::vector<RecordEntry> recorded_sends_;
  std::vector<can_frame> sent_;
  std::size_t call_ = 0, send_ = 0;
  mutable std::size_t now_ = 0;
  mutable std::int64_t last_now_ = 0;
  bool link_up_ = true;
  CanErrorState errors_;
  CanCounters counters_;
  BusLoadMeter load_;
};

// The encoder's SPI as the entry point saw it: each transfer gets the recorded reply in its place
// (none after: a failed transfer). Words out that differ from the recorded ones are counted.
class ReplaySpi final : public SpiDevice {
 public:
  void begin(Entries group) {
    transfers_.clear();
    next_ = 0;
    for (const RecordEntry& e : group) {
      if (e.kind == RecordKind::kSpi) transfers_.push_back(e);
    }
  }
  bool transfer(std::span<const std::uint16_t> tx, std::span<std::uint16_t> rx) noexcept override {
    if (next_ >= transfers_.size()) return false;
    const RecordEntry& e = transfers_[next_++];
    if (tx.size() != e.words || !std::equal(tx.begin(), tx.end(), e.spi_tx.begin())) ++mismatches;
    std::copy_n(e.spi_rx.begin(), std::min<std::size_t>(rx.size(), e.words), rx.begin());
    return e.ok;
  }
  std::uint64_t mismatches = 0;

 private:
  std::vector<RecordEntry> transfers_;
  std::size_t next_ = 0;
};

std::string describe(std::uint64_t ordinal, const RecordEntry& point,
                     const std::vector<RecordEntry>& recorded, const std::vector<can_frame>& sent) {
  std::string s = "entry point " + std::to_string(ordinal) + " (" + companion_line(point) + "): ";
  const std::size_t n = std::min(recorded.size(), sent.size());
  for (std::size_t i = 0; i < n; ++i) {
    if (!same_frame(recorded[i].frame, sent[i]))
      return s + "frame " + std::to_string(i) + " recorded " + can_frame_text(recorded[i].frame) +
             ", replayed " + can_frame_text(sent[i]);
  }
  return s + std::to_string(recorded.size()) + " frame(s) recorded, " +
         std::to_string(sent.size()) + " replayed";
}

TraceSample trace_sample(const StateSample& s, double t_s) {
  TraceSample t;
  t.t_s = t_s;
  t.tilt_rad = t.est_tilt_rad = s.tilt_rad;
  t.tilt_rate_rad_s = t.est_tilt_rate_rad_s = s.tilt_rate_rad_s;
  t.wheel_rad = s.wheel_rad;
  t.wheel_rate_rad_s = t.est_wheel_rate_rad_s = s.wheel_rate_rad_s;
  t.motor_rad = t.meas_motor_rad = s.motor_rad;
  t.est_backlash_mode = s.backlash_mode;
  t.est_backlash_rad = s.backlash_rad;
  t.voltage_cmd_V = t.voltage_applied_V = s.voltage_cmd_V;
  t.backlash_weight = s.tilt_weight;
  t.law = static_cast<ControlLaw>(s.law);
  return t;
}

// compare's metrics over the cycles it balanced, one after the other as if without a break.
RunMetrics balancing_metrics(const std::string& name, const std::vector<StateSample>& states,
                             double period_s) {
  RunResult run;
  for (const StateSample& s : states) {
    if (s.loop_state != static_cast<std::uint8_t>(LoopState::kBalancing)) continue;
    run.trace.push_back(trace_sample(s, static_cast<double>(run.trace.size()) * period_s));
  }
  return summarize(name, run, 1.0, 1.0 / period_s);
}

}  // namespace

ReplayResult replay(const Recording& r, const ReplayOptions& o) {
  Config c = parse_recorded_config(r.header.config_yaml, r.companion + " (its configuration)");
  c.rt.controller = r.header.controller;
  c.telemetry.commands_enabled = r.header.commands;
  Rig rig(c);
  ReplayBus bus(c.devices.can_bitrate_bps);
  ReplaySpi spi;
  As5047pEncoder encoder(spi);
  const LoopControllers lc =
      rig.controllers(o.controller ? *o.controller : parse_controller(c.rt.controller));
  LogRing log;
  auto telemetry = std::make_unique<Telemetry>();
  ControlLoop loop(c, rig.devices(bus, encoder), lc, log, telemetry.get());

  ReplayResult out;
  out.controller = lc.active;
  out.complete = r.lost == 0 && r.ended;
  std::vector<StateSample> states;
  const Entries entries(r.entries.data(), r.complete_entries);
  std::size_t i = 0;
  while (i < entries.size() && !is_entry_point(entries[i].kind)) ++i;  // nothing comes before one
  while (i < entries.size()) {
    std::size_t next = i + 1;
    while (next < entries.size() && !is_entry_point(entries[next].kind)) ++next;
    // A loss, or an end that is not the writer's (a crash, a kill), may have cut the last entry
    // point short: it is not a complete account.
    if (next == entries.size() && (r.lost != 0 || !r.ended)) break;
    const RecordEntry& point = entries[i];
    const Entries group = entries.subspan(i + 1, next - i - 1);
    bus.begin(group);
    spi.begin(group);
    for (const RecordEntry& e : group) {
      if (e.kind == RecordKind::kEstop) telemetry->estop.store(true);
      const auto kind = static_cast<CommandKind>(e.command);
      if (e.kind == RecordKind::kCommand &&
          !(o.controller && kind == CommandKind::kSelectController)) {
        if (!telemetry->commands.push({kind, static_cast<ControllerKind>(e.controller)}))
          throw std::runtime_error(r.companion +
                                   ": more commands in one cycle than the loop takes");
      }
    }
    switch (point.kind) {
      case RecordKind::kCycle:
        loop.cycle(point.t_ns);
        ++out.cycles;
        break;
      case RecordKind::kStop:
        loop.stop(point.t_ns);
        break;
      case RecordKind::kOverrun:
        loop.note_overrun(point.t_ns, point.n);
        break;
      default:
        loop.disarm_after_abnormal_exit(point.t_ns);
        break;
    }
    ++out.entry_points;
    out.last_entry_point_ns = point.t_ns;
    const std::vector<RecordEntry>& recorded = bus.recorded_sends();
    const std::vector<can_frame>& sent = bus.sent();
    bool same = recorded.size() == sent.size();
    for (std::size_t k = 0; same && k < sent.size(); ++k)
      same = same_frame(recorded[k].frame, sent[k]);
    if (!same) {
      if (out.mismatched_entry_points++ == 0)
        out.first_mismatch = describe(out.entry_points, point, recorded, sent);
    }
    out.recorded_frames_sent += recorded.size();
    out.frames_sent += sent.size();
    for (std::size_t k = 0; o.keep_frames && k < sent.size(); ++k) {
      const bool in_place = k < recorded.size();
      out.frames.push_back(
          {in_place ? recorded[k].t_ns : bus.last_now(), sent[k], !in_place || recorded[k].ok});
    }
    for (StateSample s; telemetry->state.pop(s);) states.push_back(s);
    for (DiagnosticsSample d; telemetry->diagnostics.pop(d);) {
    }
    for (LogRecord e; log.pop(e);) {
    }
    i = next;
  }
  out.spi_mismatches = spi.mismatches;
  out.final_state = loop.state();
  out.balancing_cycles = loop.stats().balancing_cycles;
  out.metrics = balancing_metrics(to_string(out.controller), states, c.control.period_s);
  for (const StateSample& s : states)
    out.trace.trace.push_back(trace_sample(s, (s.stamp_ns - states.front().stamp_ns) * 1e-9));
  out.trace.simulated_s = out.trace.trace.empty() ? 0.0 : out.trace.trace.back().t_s;
  return out;
}

}  // namespace balancer
