// The YAML loader: the shipped file loads, and each kind of mistake is named.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "balancer/config/config.hpp"
#include "balancer/config/controllers.hpp"

namespace balancer {
namespace {

std::string paper_text() {
  std::ifstream in(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

std::string error_of(const std::string& text) {
  try {
    (void)parse_config(text, "test.yaml");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "no error";
}

TEST(Config, PaperRobotLoadsWithTheDocumentedReinterpretations) {
  const Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  EXPECT_DOUBLE_EQ(c.robot.body_mass_kg, 2.150);
  EXPECT_DOUBLE_EQ(c.robot.wheel_radius_m, 0.05);  // the printed 0.1 read as the diameter
  EXPECT_DOUBLE_EQ(c.robot.backlash_gap_motor_rad, 0.366);
  EXPECT_NEAR(c.robot.rotor_inertia_kgm2(), 0.001401 / 324.0, 1e-15);
  EXPECT_DOUBLE_EQ(c.control.hb_rad, 0.17);
  EXPECT_DOUBLE_EQ(c.control.mb_rad, 0.6);
  EXPECT_EQ(c.simulation.backlash_model, BacklashModelKind::kSandwich);
  EXPECT_DOUBLE_EQ(c.estimation.backlash.gap_rad, 0.366);
}

TEST(Config, MistakesAreNamedWithTheirKey) {
  const std::string ok = paper_text();
  EXPECT_NE(error_of(replaced(ok, "body_mass_kg: 2.150", "body_mas_kg: 2.150"))
                .find("robot.body_mass_kg: missing"),
            std::string::npos);
  EXPECT_NE(
      error_of(replaced(ok, "  gravity_mps2: 9.81\n", "  gravity_mps2: 9.81\n  colour: red\n"))
          .find("robot.colour: unknown key"),
      std::string::npos);
  EXPECT_NE(error_of(replaced(ok, "gear_ratio: 18", "gear_ratio: eighteen"))
                .find("robot.gear_ratio: must be a number"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(ok, "gear_ratio: 18", "gear_ratio: -18"))
                .find("robot.gear_ratio: must be > 0"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(ok, "backlash_model: sandwich", "backlash_model: rubber"))
                .find("simulation.backlash_model: unknown backlash model 'rubber'"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(ok, "physics_rate_hz: 20000", "physics_rate_hz: 15500"))
                .find("simulation.physics_rate_hz: must be a whole multiple"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(ok, "hb_rad: 0.17", "hb_rad: 0.7"))
                .find("control.weighting.hb_rad: must be < mb_rad"),
            std::string::npos);
  EXPECT_NE(error_of("robot: [1, 2").find("not valid YAML"), std::string::npos);
}

TEST(Config, TelemetrySettingsThatCannotWorkAreRefused) {
  const std::string ok = paper_text();
  const Config c = load_config(BALANCER_CONFIG_DIR "/paper-robot.yaml");
  EXPECT_FALSE(c.telemetry.commands_enabled) << "commands are off unless enabled";
  EXPECT_NE(c.telemetry.cyclone_config.find("cyclonedds-loopback.xml"), std::string::npos);
  EXPECT_EQ(c.telemetry.cyclone_config.front(), '/') << "resolved beside the robot's file";
  EXPECT_NE(error_of(replaced(ok, "publisher_priority: 10", "publisher_priority: 80"))
                .find("telemetry.publisher_priority: must be below rt.priority"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(ok, "start_armed: true", "start_armed: false"))
                .find("telemetry.commands.start_armed: false needs"),
            std::string::npos)
      << "nothing could ever arm it";
  EXPECT_NE(error_of(replaced(ok, "state_decimation: 1", "state_decimation: 0"))
                .find("telemetry.state_decimation: must be within 1..1000"),
            std::string::npos);
  EXPECT_NE(error_of(replaced(ok, "  enabled: true\n  domain_id", "  enabled: yes\n  domain_id"))
                .find("telemetry.enabled: must be true or false"),
            std::string::npos);
}

// Later files replace an earlier one's keys (config/lockstep.yaml over the robot's file).
TEST(Config, AnOverlayReplacesKeysAndMessagesNameEveryFile) {
  const std::string robot = BALANCER_CONFIG_DIR "/paper-robot.yaml";
  const Config wall = load_config(robot);
  EXPECT_EQ(wall.rt.clock, "wall") << "a robot's file runs on the wall clock";
  const Config sim = load_config({robot, BALANCER_CONFIG_DIR "/lockstep.yaml"});
  EXPECT_EQ(sim.rt.clock, "simulation");
  EXPECT_EQ(sim.rt.priority, wall.rt.priority) << "keys the overlay does not name stay";
  EXPECT_EQ(sim.telemetry.cyclone_config, wall.telemetry.cyclone_config)
      << "a path stays relative to the file that set it";
  EXPECT_EQ(sim.source, robot + " + " BALANCER_CONFIG_DIR "/lockstep.yaml");
  const std::string dir = ::testing::TempDir();
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + name) << text;
    return dir + name;
  };
  const std::string bad = write("overlay-bad.yaml", "rt:\n  clock: sundial\n");
  try {
    (void)load_config({robot, bad});
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(robot + " + " + bad + ": rt.clock: must be 'wall'"),
              std::string::npos)
        << e.what();
  }
  const std::string typo = write("overlay-typo.yaml", "rt:\n  clok: simulation\n");
  EXPECT_THROW((void)load_config({robot, typo}), std::runtime_error) << "rt.clok: unknown key";
  const std::string list = write("overlay-list.yaml", "- rt\n");
  EXPECT_THROW((void)load_config({robot, list}), std::runtime_error) << "not a map";
}

TEST(Config, MissingFileIsNamed) {
  try {
    (void)load_config("/nonexistent/robot.yaml");
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.yaml: cannot open"),
              std::string::npos);
  }
}

TEST(Config, ControllerNames) {
  for (const auto k : kAllControllers) EXPECT_EQ(parse_controller(to_string(k)), k);
  EXPECT_THROW((void)parse_controller("mpc"), std::invalid_argument);
}

}  // namespace
}  // namespace balancer
