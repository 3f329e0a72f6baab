#pragma once
// The gear's gap 2*alpha, identified from the motor encoder and the IMU while the robot balances
// and the gap routine's dither (control/gap_dither.hpp) throws the rotor from flank to flank.
//
// What the encoder cannot see is the load side of the gear. The axle momentum balance of
// load_observer.hpp gives it, integrated once more: with H = a_p p' + a_w w' + c_r m' and
// dH/dt = mp g lg sin p (+ pushes), the wheel angle is w = (∫H - a_p p - c_r m) / a_w (+ the small
// cos p terms), so the gear's deflection, motor side, delta = m - n (w - p), reads
//   phi = m (1 + n c_r / a_w) - (n / a_w) ∫∫ mp g lg sin p + n (a_p / a_w + 1) p,
// from the raw encoder angle m, the integrated bias-corrected gyro p and the estimated tilt (only
// in the gravity term). phi = delta + drift: an unknown H0 (a line), the tilt estimate's error in
// the gravity term (a slow curve), the pushes (kinks). Over 50-100 ms the drift is a line to about
// 0.01-0.02 rad; the gap is found there, two ways:
//  - Plateaus (a stiff drivetrain): 15-60 ms after each dither reversal the rotor is pressed on
//    one flank. A line plus a step fitted through two consecutive plateaus gives the jump from
//    flank to flank: 2 alpha plus the drivetrain's twist under the pressing torque, which grows
//    with the dither's amplitude. The medians at A and at 2A extrapolate it to zero torque:
//    2 alpha = 2 jump(A) - jump(2A).
//  - Rebounds (a compliant drivetrain, the sandwich model's shaft): the rotor does not stay on a
//    flank but bounces off it, a half oscillation at the contact frequency w_c of the rotor on the
//    drivetrain's compliance. Around each turning point of phi (detrended over 1 s), the level at
//    which the excursion lasts pi / w_c is where the teeth met; two consecutive turning points'
//    levels are 2 alpha apart. w_c comes from the robot file (shaft stiffness, rotor and load
//    inertia), so this estimate is as good as that stiffness.
// A drivetrain that rebounds more often than the dither reverses is taken as compliant.

#include <array>
#include <cstddef>

#include "balancer/estimation/load_observer.hpp"
#include "balancer/model/robot_params.hpp"

namespace balancer {

struct GapIdentifierParams {
  double period_s = 0.001;
  double gear_ratio = 18.0;
  AxleMomentumModel model;
  /// The rotor oscillating on the drivetrain's compliance, contact closed (rad/s).
  double contact_frequency_rad_s = 220.0;
  /// A turning point of phi counts once phi is this far back from it (a few encoder steps).
  double turn_hysteresis_rad = 0.037;
  double plateau_from_s = 0.015;  ///< after each dither reversal
  double plateau_to_s = 0.060;
};

/// The momentum model and the contact frequency sqrt(k (1/Jr + 1/J_load)) of the robot, with
/// k = shaft_stiffness / Gr^2 per drive and J_load the body-and-wheels' inertia against the gear.
[[nodiscard]] GapIdentifierParams gap_identifier_params(const RobotParams& robot, double period_s,
                                                        double turn_hysteresis_rad);

/// One control period's inputs.
struct GapSample {
  double motor_angle_rad = 0.0;   ///< raw encoder angle, relative to the body, motor side
  double gyro_rad_s = 0.0;        ///< raw gyro
  double gyro_bias_rad_s = 0.0;   ///< the tilt filter's bias estimate (held from the first sample)
  double tilt_rad = 0.0;          ///< estimated
  double wheel_rate_rad_s = 0.0;  ///< estimated, absolute (only the small cos p term uses it)
  double dither_V = 0.0;          ///< the routine's dither this period; 0: not identifying
};

enum class GapMethod { kNone, kPlateaus, kRebounds };
[[nodiscard]] const char* to_string(GapMethod m) noexcept;

struct GapEstimate {
  double gap_rad = 0.0;  ///< 2 alpha, motor side; NaN until one method has enough data
  GapMethod method = GapMethod::kNone;
  double dither_s = 0.0;         ///< seconds of dither seen
  int plateau_jumps = 0;         ///< flank-to-flank jumps measured
  int rebounds = 0;              ///< rebound tips measured
  double plateau_gap_rad = 0.0;  ///< each method's estimate (NaN: not enough data)
  double rebound_gap_rad = 0.0;
  double jump_low_rad = 0.0;   ///< the median flank-to-flank jump at the dither's A
  double jump_high_rad = 0.0;  ///< and at 2A
};

class GapIdentifier {
 public:
  explicit GapIdentifier(const GapIdentifierParams& p);  ///< throws on bad parameters
  /// Realtime: noexcept, allocation-free, bounded (a 1000-sample analysis every 250 samples).
  /// Samples with dither_V == 0 are ignored.
  void update(const GapSample& s) noexcept;
  [[nodiscard]] const GapEstimate& estimate() const noexcept { return estimate_; }
  void reset() noexcept;  ///< forget everything: a new routine

 private:
  static constexpr std::size_t kWindow = 1000;  ///< rebound analysis window (samples)
  static constexpr std::size_t kHop = 250;      ///< analysed every this many samples
  static constexpr std::size_t kStore = 512;    ///< measurements kept per kind (ring)

  // Least-squares sums of one plateau window, time from the window's start, phi from its first.
  struct Window {
    double n = 0, t = 0, tt = 0, y = 0, ty = 0;
    double t0 = 0, y0 = 0;
    bool complete = false;
  };
  struct Store {
    std::array<double, kStore> v{};
    std::size_t count = 0;  ///< total pushed
    void push(double x) noexcept { v[count++ % kStore] = x; }
    [[nodiscard]] std::size_t size() const noexcept { return count < kStore ? count : kStore; }
  };

  void plateau_sample(double phi, double dither_V) noexcept;
  void rebound_analysis() noexcept;
  [[nodiscard]] double level_of_tip(std::size_t tip, bool is_max, std::size_t first,
                                    std::size_t last) const noexcept;
  [[nodiscard]] double quantile(const Store& s, double q) const noexcept;
  [[nodiscard]] double median_uncertainty(const Store& s) const noexcept;
  void refresh_estimate() noexcept;

  GapIdentifierParams p_;
  // phi's integrals
  double tilt_ = 0.0, gravity_ = 0.0, gravity2_ = 0.0, cos_term_ = 0.0;
  double previous_rate_ = 0.0, gyro_bias_ = 0.0;
  long samples_ = 0;
  // plateaus
  double dither_sign_ = 0.0, dither_level_ = 0.0, low_level_ = 0.0;
  long reversal_at_ = -1;
  std::size_t reversals_ = 0;
  Window previous_, current_;
  double previous_level_ = 0.0;
  Store jumps_low_, jumps_high_;
  // rebounds
  std::array<double, kWindow> ring_{};
  std::array<double, kWindow> psi_{};        ///< the window, detrended
  std::array<std::size_t, kWindow> tips_{};  ///< its turning points
  std::array<bool, kWindow> maxima_{};
  Store rebounds_;  ///< |level difference| of consecutive rebound tips
  std::size_t rebound_tips_ = 0;
  mutable std::array<double, kStore> scratch_{};
  Store merged_;  ///< refresh_estimate's selection
  GapEstimate estimate_;
};

}  // namespace balancer
