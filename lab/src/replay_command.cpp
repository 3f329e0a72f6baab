#include "balancer/lab/replay_command.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <stdexcept>

#include "balancer/lab/replay.hpp"
#include "balancer/lab/report.hpp"

namespace balancer {
namespace {

// compare's metrics, less those only the model's truth has (the gap, the contacts, the speed).
nlohmann::json estimate_metrics(const RunMetrics& m) {
  nlohmann::json j = to_json(m);
  for (const char* truth :
       {"gap_open_fraction", "gear_contacts_per_s", "contact_speed_median_rad_s",
        "contact_speed_max_rad_s", "sim_speed_x_realtime", "fell"})
    j.erase(truth);
  return j;
}

nlohmann::json to_json(const ReplayResult& r) {
  return {{"controller", to_string(r.controller)},
          {"entry_points", r.entry_points},
          {"cycles", r.cycles},
          {"frames_sent", r.frames_sent},
          {"recorded_frames_sent", r.recorded_frames_sent},
          {"mismatched_entry_points", r.mismatched_entry_points},
          {"first_mismatch", r.first_mismatch},
          {"spi_mismatches", r.spi_mismatches},
          {"complete", r.complete},
          {"last_entry_point_ns", r.last_entry_point_ns},
          {"final_state", to_string(r.final_state)},
          {"balancing_cycles", r.balancing_cycles},
          {"metrics", estimate_metrics(r.metrics)}};
}

void print_text(const ReplayResult& r, bool recorded) {
  std::cout << "replayed with " << to_string(r.controller)
            << (recorded ? " (the recorded controller)" : " (open loop: the recorded robot)")
            << ": " << r.entry_points << " entry points, " << r.cycles << " cycles, "
            << r.frames_sent << " frames sent (" << r.recorded_frames_sent << " recorded), "
            << r.balancing_cycles << " cycles balancing, ends " << to_string(r.final_state) << '\n';
  if (r.entry_points == 0) {
    std::cout << "  nothing to compare: no complete entry point\n";
  } else if (r.mismatched_entry_points == 0) {
    std::cout << "  every frame as recorded, bit for bit"
              << (r.complete ? ""
                             : ", up to the loss or the cut (compared to " +
                                   std::to_string(r.last_entry_point_ns * 1e-9) + " s)")
              << '\n';
  } else {
    std::cout << "  " << r.mismatched_entry_points
              << " entry points differ; the first: " << r.first_mismatch << '\n';
  }
  if (r.spi_mismatches != 0)
    std::cout << "  " << r.spi_mismatches << " encoder transfers sent other words than recorded\n";
  const RunMetrics& m = r.metrics;
  if (!recorded && std::isfinite(m.tilt_p2p_rad)) {
    std::printf(
        "  its command while balancing: control rms %.2f V (the tilt is the recorded "
        "robot's: open loop)\n",
        m.control_rms_v);
  } else if (std::isfinite(m.tilt_p2p_rad)) {
    std::printf(
        "  estimate while balancing: tilt p2p %.4f rad, rms %.4f rad, rate rms %.3f rad/s, "
        "resonance %.1f Hz, control rms %.2f V, backlash mode %.0f %%\n",
        m.tilt_p2p_rad, m.tilt_rms_rad, m.rate_rms_rad_s, m.resonance_hz, m.control_rms_v,
        100.0 * m.backlash_mode_fraction);
  } else {
    std::cout << "  less than 1 s of balancing after its first second: no metrics\n";
  }
}

}  // namespace

CLI::App* add_replay_command(CLI::App& app, ReplayArgs& a) {
  auto* c = app.add_subcommand(
      "replay",
      "feed a recording (balancerd --record FILE) through balancerd's loop and compare its frames "
      "with the recorded ones, or show what another controller would have commanded");
  c->add_option("FILE", a.file, "the recording (FILE, with FILE.companion beside it)")->required();
  c->add_option("--controller", a.controller,
                "lqr, pid, switching, weighted or load-lqr instead of the recorded controller")
      ->check(CLI::IsMember(controller_names()));
  c->add_flag("--json", a.json, "print one JSON object");
  c->add_option("--emit", a.emit,
                "write the frames the replay sent to OUT, in can-utils' log format (as FILE)");
  return c;
}

int run_replay(const ReplayArgs& a) {
  const Recording rec = read_recording(a.file);
  ReplayOptions own;
  own.keep_frames = !a.emit.empty();
  const ReplayResult recorded = replay(rec, own);
  const bool other = !a.controller.empty() && parse_controller(a.controller) != recorded.controller;
  ReplayResult chosen;
  if (other) {
    ReplayOptions o;
    o.controller = parse_controller(a.controller);
    o.keep_frames = !a.emit.empty();
    chosen = replay(rec, o);
  }
  const ReplayResult& shown = other ? chosen : recorded;
  if (!a.emit.empty()) {
    std::ofstream out(a.emit, std::ios::trunc);
    if (!out) throw std::runtime_error(a.emit + ": cannot write the --emit file");
    for (const ReplayedFrame& f : shown.frames) {
      if (f.on_bus) out << can_log_line(f.frame, f.t_ns, rec.header.interface) << '\n';
    }
    if (!out.flush()) throw std::runtime_error(a.emit + ": write failed");
  }
  const bool bit_exact = recorded.entry_points > 0 && recorded.mismatched_entry_points == 0 &&
                         recorded.spi_mismatches == 0;
  const std::string this_build = RecordingHeader::this_build();
  if (a.json) {
    nlohmann::json j;
    j["file"] = a.file;
    j["clock"] = rec.header.clock;
    j["recorded_controller"] = rec.header.controller;
    j["recording_lost"] = rec.lost;
    j["recorded_entries"] = rec.entries.size();
    j["ended"] = rec.ended;
    j["recorded_build"] = rec.header.build;
    j["replay_build"] = this_build;
    j["bit_exact"] = bit_exact;
    j["recorded"] = to_json(recorded);
    if (other) {
      j["replayed"] = to_json(chosen);
      // From the same measurements: only its commands are its own, the tilt is the robot's.
      j["replayed"]["open_loop"] = true;
    }
    std::cout << j.dump(2) << '\n';
  } else {
    std::cout << a.file << ": clock " << rec.header.clock << ", controller "
              << rec.header.controller << ", " << rec.entries.size() << " entries"
              << (rec.lost != 0 ? ", " + std::to_string(rec.lost) +
                                      " lost by the recorder (replayed up to the first loss)"
                                : ", none lost")
              << '\n';
    if (!rec.ended)
      std::cout << "  no end line: the recording was cut off (a crash, a kill, a full disk)\n";
    if (rec.header.build != this_build)
      std::cout << "  recorded by " << rec.header.build << ", replayed by " << this_build
                << ": floating point may differ\n";
    print_text(recorded, true);
    if (other) print_text(chosen, false);
  }
  return bit_exact ? 0 : 1;
}

}  // namespace balancer
