#pragma once
// balancer-lab identify-gap: the gap routine on the nonlinear model. The robot balances with
// load-lqr, the routine's dither runs for its duration, and the identifier (the same code as
// balancerd's, estimation/gap_identifier.hpp) is fed each control period's measurements and
// estimates. The plant's gap is known here, so the estimate's error is too.

#include <cstdint>
#include <string>

#include "balancer/config/simulation_file.hpp"
#include "balancer/control/gap_dither.hpp"
#include "balancer/estimation/gap_identifier.hpp"
#include "balancer/lab/closed_loop.hpp"

namespace balancer {

struct GapIdentification {
  GapEstimate estimate;
  double plant_gap_rad = 0.0;  ///< the plant's 2 alpha, motor side
  double error = 0.0;          ///< estimate / plant - 1 (NaN without an estimate)
  bool fell = false;
  double max_tilt_rad = 0.0;  ///< the largest |tilt| while the dither ran (truth)
};

/// o: plant, seed and plant robot as for compare; its dither and duration are set here (the
/// routine from 1 s, then 0.5 s more). Set-up code.
[[nodiscard]] GapIdentification identify_gap(const SimulationSetup& c, RunOptions o,
                                             const GapDither& dither);

/// docs/results.md's gap table: the routine on every sweep variant's plant robot (sweep.hpp) and
/// backlash plant, over the seeds, with the identifier's parameters from the shipped robot.
[[nodiscard]] std::string gap_identification_markdown(const SimulationSetup& c,
                                                      std::uint64_t first_seed,
                                                      std::uint64_t last_seed, unsigned jobs);

}  // namespace balancer
