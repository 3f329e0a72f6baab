// balancer-lab as a user runs it: its JSON contracts and its errors.
#include <gtest/gtest.h>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <array>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

namespace {

struct Output {
  int status;
  std::string text;
};

Output run(const std::string& args) {
  const std::string cmd = std::string(BALANCER_LAB_EXE) + " " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (pipe == nullptr) return {-1, "popen failed"};
  std::string text;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), buf.size(), pipe) != nullptr) text += buf.data();
  const int rc = pclose(pipe);
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, text};
}

TEST(LabCli, LqrJsonHasTheContractAndAStableClosedLoop) {
  const Output o = run("lqr --json");
  ASSERT_EQ(o.status, 0) << o.text;
  const auto j = nlohmann::json::parse(o.text);
  EXPECT_DOUBLE_EQ(j.at("dt").get<double>(), 0.001);
  ASSERT_EQ(j.at("A").size(), 4u);
  ASSERT_EQ(j.at("A")[0].size(), 4u);
  ASSERT_EQ(j.at("B").size(), 4u);
  ASSERT_EQ(j.at("K").size(), 1u);
  ASSERT_EQ(j.at("K")[0].size(), 4u);
  ASSERT_EQ(j.at("Q").size(), 4u);
  ASSERT_EQ(j.at("R").size(), 1u);
  // Recompute the closed loop A - B K from the printed matrices: every eigenvalue printed is
  // inside the unit circle, and their product equals det(A - BK) (computed here by hand).
  double m[4][4];
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      m[r][c] =
          j["A"][r][c].get<double>() - j["B"][r][0].get<double>() * j["K"][0][c].get<double>();
  double det = 1.0;  // Gaussian elimination with partial pivoting
  for (int c = 0; c < 4; ++c) {
    int p = c;
    for (int r = c + 1; r < 4; ++r)
      if (std::abs(m[r][c]) > std::abs(m[p][c])) p = r;
    if (p != c) {
      for (int k = 0; k < 4; ++k) std::swap(m[p][k], m[c][k]);
      det = -det;
    }
    det *= m[c][c];
    for (int r = c + 1; r < 4; ++r) {
      const double f = m[r][c] / m[c][c];
      for (int k = c; k < 4; ++k) m[r][k] -= f * m[c][k];
    }
  }
  double re = 1.0, im = 0.0;
  ASSERT_EQ(j.at("closed_loop_eigenvalues").size(), 4u);
  for (const auto& ev : j["closed_loop_eigenvalues"]) {
    const double a = ev[0].get<double>(), b = ev[1].get<double>();
    EXPECT_LT(std::hypot(a, b), 1.0);
    const double nre = re * a - im * b;
    im = re * b + im * a;
    re = nre;
  }
  EXPECT_NEAR(re, det, 1e-9 * std::abs(det) + 1e-15);
  EXPECT_NEAR(im, 0.0, 1e-9);
}

TEST(LabCli, CompareJsonHasOneRunPerController) {
  const Output o = run("compare --duration 4 --json");
  ASSERT_EQ(o.status, 0) << o.text;
  const auto j = nlohmann::json::parse(o.text);
  ASSERT_EQ(j.at("runs").size(), 5u);
  const char* names[] = {"lqr", "pid", "switching", "weighted", "load-lqr"};
  for (int i = 0; i < 5; ++i) {
    const auto& r = j["runs"][i];
    EXPECT_EQ(r.at("controller").get<std::string>(), names[i]);
    for (const char* key : {"fell", "tilt_p2p_rad", "tilt_rms_rad", "rate_rms_rad_s",
                            "resonance_hz", "resonance_amplitude_db", "backlash_mode_fraction",
                            "control_rms_v", "sim_speed_x_realtime"}) {
      EXPECT_TRUE(r.contains(key)) << key;
    }
    EXPECT_GT(r["sim_speed_x_realtime"].get<double>(), 1.0);  // faster than real time
  }
  // Same seed, same numbers (the JSON minus the wall-clock speed).
  const Output again = run("compare --duration 4 --json");
  auto k = nlohmann::json::parse(again.text);
  auto j2 = j;
  for (auto* x : {&j2, &k})
    for (auto& r : (*x)["runs"]) r.erase("sim_speed_x_realtime");
  EXPECT_EQ(j2, k);
}

TEST(LabCli, BadArgumentsAreNamed) {
  Output o = run("compare --plant rubber");
  EXPECT_NE(o.status, 0);
  EXPECT_NE(o.text.find("rubber"), std::string::npos) << o.text;
  o = run("lqr --config /nonexistent.yaml");
  EXPECT_NE(o.status, 0);
  EXPECT_NE(o.text.find("/nonexistent.yaml"), std::string::npos) << o.text;
  o = run("compare --duration 1");
  EXPECT_NE(o.status, 0);
  EXPECT_NE(o.text.find("--duration"), std::string::npos) << o.text;
  o = run("frobnicate");
  EXPECT_NE(o.status, 0);
  // A recording without its companion, and a controller that does not exist.
  o = run("replay /nonexistent/frames.log");
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.text.find("/nonexistent/frames.log.companion: cannot read"), std::string::npos)
      << o.text;
  o = run("replay /nonexistent/frames.log --controller fuzzy");
  EXPECT_NE(o.status, 0);
  EXPECT_NE(o.text.find("fuzzy"), std::string::npos) << o.text;
}

// plot: compare's time series drawn again; the figures' data is the input's, sample for sample.
TEST(LabCli, PlotDrawsCompareCsvAndNamesWhatItCannotRead) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("balancer-plot-" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  Output o = run("compare --duration 3 --csv " + (dir / "csv").string());
  ASSERT_EQ(o.status, 0) << o.text;
  o = run("plot " + (dir / "csv/lqr.csv").string() + " " + (dir / "csv/load-lqr.csv").string() +
          " --out " + (dir / "png").string());
  ASSERT_EQ(o.status, 0) << o.text;
  for (const char* png : {"lqr.png", "load-lqr.png", "overlay.png"}) {
    std::ifstream in(dir / "png" / png, std::ios::binary);
    char magic[4] = {};
    in.read(magic, 4);
    EXPECT_EQ(std::string(magic + 1, 3), "PNG") << png;
  }
  const auto column = [](const std::filesystem::path& file, std::size_t index) {
    std::ifstream in(file);
    std::vector<std::string> out;
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::stringstream cells(line);
      std::string cell;
      for (std::size_t i = 0; i <= index; ++i) std::getline(cells, cell, ',');
      out.push_back(cell);
    }
    return out;
  };
  const auto tilt_in = column(dir / "csv/lqr.csv", 1);
  EXPECT_EQ(tilt_in.size(), 3000u);
  EXPECT_EQ(column(dir / "png/data/lqr.csv", 1), tilt_in) << "the tilt drawn is the input's";
  std::ofstream(dir / "other.csv") << "time,angle\n0,1\n";
  o = run("plot " + (dir / "other.csv").string());
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.text.find("other.csv: neither balancer-echo's state CSV"), std::string::npos)
      << o.text;
  o = run("plot " + (dir / "nothing.csv").string());
  EXPECT_NE(o.text.find("nothing.csv: cannot read it"), std::string::npos) << o.text;
  o = run("plot " + (dir / "run.mcap").string());
  EXPECT_NE(o.text.find("run.mcap: cannot read it"), std::string::npos) << o.text;
  std::ofstream(dir / "text.mcap") << "time,angle\n0,1\n";
  o = run("plot " + (dir / "text.mcap").string());
  EXPECT_NE(o.text.find("text.mcap: not an MCAP file (no magic)"), std::string::npos) << o.text;
  std::filesystem::remove_all(dir);
}

TEST(LabCli, IdentifyGapJsonHasTheGapAndTheSeconds) {
  const Output o = run("identify-gap --plant hysteresis --seed 2 --json");
  ASSERT_EQ(o.status, 0) << o.text;
  const auto j = nlohmann::json::parse(o.text);
  EXPECT_EQ(j.at("plant").get<std::string>(), "hysteresis");
  EXPECT_EQ(j.at("seed").get<int>(), 2);
  EXPECT_DOUBLE_EQ(j.at("seconds").get<double>(), 10.0);
  EXPECT_DOUBLE_EQ(j.at("plant_gap_rad").get<double>(), 0.366);  // config/paper-robot.yaml
  const double gap = j.at("gap_rad").get<double>();
  EXPECT_NEAR(gap, 0.366, 0.0366);
  EXPECT_NEAR(j.at("error").get<double>(), gap / 0.366 - 1.0, 1e-12);
  EXPECT_EQ(j.at("method").get<std::string>(), "plateaus");
  EXPECT_FALSE(j.at("fell").get<bool>());
  for (const char* key : {"plateau_gap_rad", "rebound_gap_rad", "plateau_jumps", "rebounds",
                          "jump_low_rad", "jump_high_rad", "dither", "controller"})
    EXPECT_TRUE(j.contains(key)) << key;
  const Output both = run("identify-gap --table 1 --seed 3");
  EXPECT_NE(both.status, 0);
  EXPECT_NE(both.text.find("excludes"), std::string::npos)
      << "--table is over seeds: " << both.text;
  const Output bad = run("identify-gap --dither-hz 2.3");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.text.find("frequency_hz"), std::string::npos) << bad.text;
}

TEST(LabCli, SweepNamesItsBadArguments) {
  Output o = run("sweep --variants gap-x3");
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.text.find("gap-x3"), std::string::npos) << o.text;
  EXPECT_NE(o.text.find("gap-x2"), std::string::npos) << "names the known variants: " << o.text;
  o = run("sweep --seeds 5-1");
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.text.find("--seeds"), std::string::npos) << o.text;
  o = run("sweep --seeds x");
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.text.find("--seeds"), std::string::npos) << o.text;
  o = run("sweep --from-csv " BALANCER_SOURCE_DIR "/config/paper-robot.yaml");
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.text.find("sweep CSV: line 1"), std::string::npos) << o.text;
}

}  // namespace

namespace {

TEST(LabCli, ZnJsonOfTheSeedsStablePlant) {
  const Output o = run("zn --num 1 --den 1,4,6,4,1 --json");
  ASSERT_EQ(o.status, 0) << o.text;
  const auto j = nlohmann::json::parse(o.text);
  EXPECT_NEAR(j.at("wu").get<double>(), 1.0, 1e-9);
  EXPECT_NEAR(j.at("ku").get<double>(), 4.0, 1e-9);
  EXPECT_NEAR(j.at("tu").get<double>(), 2.0 * M_PI, 1e-9);
  const auto& pid = j.at("rules").at("pid");
  EXPECT_NEAR(pid.at("kp").get<double>(), 2.4, 1e-9);
  EXPECT_NEAR(pid.at("ti").get<double>(), M_PI, 1e-9);
  EXPECT_NEAR(pid.at("td").get<double>(), M_PI / 4.0, 1e-9);
  EXPECT_NEAR(pid.at("ki").get<double>(), 2.4 / M_PI, 1e-9);
  EXPECT_NEAR(pid.at("kd").get<double>(), 2.4 * M_PI / 4.0, 1e-9);
  EXPECT_EQ(j.at("rules").at("p").size(), 1u);
  EXPECT_EQ(j.at("rules").at("pi").size(), 3u);
}

TEST(LabCli, ServoVerbsNameWhatIsWrong) {
  const Output none = run("zn --num 1 --den 1,1 --json");
  EXPECT_EQ(none.status, 2);
  EXPECT_NE(none.text.find("no phase crossover"), std::string::npos) << none.text;
  const Output bad = run("zn --num 1,a --den 1,1");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.text.find("--num: 'a'"), std::string::npos) << bad.text;
  const Output small = run("df --deadband 0.2 --amplitude 0.05 --json");
  EXPECT_EQ(small.status, 2);
  EXPECT_NE(small.text.find("below d/2"), std::string::npos) << small.text;
  const Output pid = run("step --num 1 --den 1,1 --pid 1,2");
  EXPECT_EQ(pid.status, 2);
  EXPECT_NE(pid.text.find("KP,KI,KD"), std::string::npos) << pid.text;
  const Output load = run("step --num 1 --den 1,1 --pid 1,1,0 --load-step 5");
  EXPECT_EQ(load.status, 2);
  EXPECT_NE(load.text.find("--load-step"), std::string::npos) << load.text;
}

TEST(LabCli, DfStepAndLimitCycleJson) {
  const Output df = run("df --deadband 0.1 --amplitude 0.1 --json");
  ASSERT_EQ(df.status, 0) << df.text;
  const auto d = nlohmann::json::parse(df.text);
  // d/a = 1: Re = 1/2, Im = -1/pi (eq. 3 by hand).
  EXPECT_NEAR(d.at("re").get<double>(), 0.5, 1e-12);
  EXPECT_NEAR(d.at("im").get<double>(), -1.0 / M_PI, 1e-12);
  EXPECT_NEAR(d.at("gain").get<double>(), std::hypot(0.5, 1.0 / M_PI), 1e-12);
  EXPECT_NEAR(d.at("phase_deg").get<double>(), std::atan2(-1.0 / M_PI, 0.5) * 180.0 / M_PI, 1e-9);
  const Output st =
      run("step --num 1 --den 1,4,6,4,1 --pid zn --backlash 0.05 --noise 0.01 --json");
  ASSERT_EQ(st.status, 0) << st.text;
  const auto s = nlohmann::json::parse(st.text);
  for (const char* k : {"rise_time_s", "peak_time_s", "overshoot_pct", "settling_time_s", "iae",
                        "steady_state_error", "peak_error_after_load_step"}) {
    EXPECT_TRUE(s.contains(k)) << k;
  }
  EXPECT_GT(s.at("overshoot_pct").get<double>(), 0.0);
  const Output lc =
      run("limit-cycle --num 1 --den 0.8,1,0 --delay 0.2 --pid zn --deadband 0.1 --json");
  ASSERT_EQ(lc.status, 0) << lc.text;
  const auto l = nlohmann::json::parse(lc.text);
  ASSERT_TRUE(l.at("predicted").is_array());
  ASSERT_TRUE(l.at("simulated").is_object());
  EXPECT_NEAR(l["simulated"]["period_s"].get<double>(), l["predicted"][0]["period_s"].get<double>(),
              0.02 * l["predicted"][0]["period_s"].get<double>());
  const Output stable = run("limit-cycle --num 1 --den 1,4,6,4,1 --pid zn --deadband 0.05 --json");
  ASSERT_EQ(stable.status, 0) << stable.text;
  EXPECT_EQ(nlohmann::json::parse(stable.text).at("predicted"), "none");
}

}  // namespace
