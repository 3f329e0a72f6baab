// balancer-lab as a user runs it: its JSON contracts and its errors.
#include <gtest/gtest.h>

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
  ASSERT_EQ(j.at("runs").size(), 4u);
  const char* names[] = {"lqr", "pid", "switching", "weighted"};
  for (int i = 0; i < 4; ++i) {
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
}

}  // namespace
