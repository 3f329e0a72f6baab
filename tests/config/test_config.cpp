// The YAML loaders: the shipped files load, each kind of mistake is named with its key, and every
// key of every shipped file rejects every mutation of it (generated from the files themselves).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "balancer/config/ball_screw_file.hpp"
#include "balancer/config/config.hpp"
#include "balancer/config/simulation_file.hpp"
#include "balancer/control/controllers.hpp"
#include "support/environment_variable.hpp"
#include "support/source_tree.hpp"

namespace balancer {
namespace {

const std::string kRobotFile = BALANCER_CONFIG_DIR "/paper-robot.yaml";
const std::string kSimulationFile = BALANCER_CONFIG_DIR "/simulation.yaml";
const std::string kBallScrewFile = BALANCER_CONFIG_DIR "/ball-screw.yaml";

std::string text_of(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return at == std::string::npos ? text : text.replace(at, from.size(), to);
}

// The problems of a load, one per line ("no error" if it loaded).
template <typename Load>
std::string error_of(Load&& load) {
  try {
    load();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

std::string robot_error(const std::string& text) {
  return error_of([&] { (void)parse_config(text, kRobotFile); });
}

std::string simulation_error(const std::string& text) {
  return error_of([&] { (void)parse_simulation(load_config(kRobotFile), text, kSimulationFile); });
}

std::string ball_screw_error(const std::string& text) {
  return error_of([&] { (void)parse_ball_screw(text, kBallScrewFile); });
}

TEST(Config, PaperRobotLoadsWithTheDocumentedReinterpretations) {
  const SimulationSetup c = load_simulation(kRobotFile);
  EXPECT_DOUBLE_EQ(c.robot.body_mass_kg, 2.150);
  EXPECT_DOUBLE_EQ(c.robot.wheel_radius_m, 0.05);  // the printed 0.1 read as the diameter
  EXPECT_DOUBLE_EQ(c.robot.backlash_gap_motor_rad, 0.366);
  EXPECT_NEAR(c.robot.rotor_inertia_kgm2(), 0.001401 / 324.0, 1e-15);
  EXPECT_DOUBLE_EQ(c.control.hb_rad, 0.17);
  EXPECT_DOUBLE_EQ(c.control.mb_rad, 0.6);
  EXPECT_DOUBLE_EQ(c.estimation.backlash.gap_rad, 0.366);
  EXPECT_DOUBLE_EQ(c.estimation.imu_height_m, 0.10) << "the robot's geometry, not the simulator's";
  EXPECT_EQ(c.simulation.backlash_model, BacklashModelKind::kSandwich);
  EXPECT_DOUBLE_EQ(c.simulation.vesc_firmware_timeout_s, 1.0);
  EXPECT_DOUBLE_EQ(c.power.battery_V, 12.0);
  EXPECT_EQ(c.source, kRobotFile);
  EXPECT_EQ(c.simulation_source, kSimulationFile) << "simulation.yaml beside the robot's file";
}

TEST(Config, MistakesAreNamedWithTheirKey) {
  const std::string ok = text_of(kRobotFile);
  EXPECT_NE(robot_error(replaced(ok, "body_mass_kg: 2.150", "body_mas_kg: 2.150"))
                .find("robot.body_mass_kg: missing"),
            std::string::npos);
  EXPECT_NE(
      robot_error(replaced(ok, "  gravity_mps2: 9.81 ", "  colour: red\n  gravity_mps2: 9.81 "))
          .find("robot.colour: unknown key"),
      std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "gear_ratio: 18", "gear_ratio: eighteen"))
                .find("robot.gear_ratio: must be a number, got 'eighteen'"),
            std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "gear_ratio: 18", "gear_ratio: -18"))
                .find("robot.gear_ratio: must be within 1..1000, got -18"),
            std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "fall_tilt_rad: 0.8", "fall_tilt_rad: 1e300"))
                .find("rt.fall_tilt_rad: must be within"),
            std::string::npos)
      << "every number has an upper bound";
  EXPECT_NE(robot_error(replaced(ok, "can_interface: can0", "can_interface: {a: 1}"))
                .find("devices.can_interface: must be text, got a map"),
            std::string::npos)
      << "not yaml-cpp's bare 'bad conversion'";
  EXPECT_NE(robot_error(replaced(ok, "hb_rad: 0.17", "hb_rad: 0.7"))
                .find("control.weighting.hb_rad: must be < mb_rad"),
            std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "arm_timeout_s: 30", "arm_timeout_s: 0.5"))
                .find("rt.arm_timeout_s: must be 0 (never) or longer than estimator_warmup_s"),
            std::string::npos)
      << "an arm that could never lead to balancing";
  EXPECT_EQ(robot_error(replaced(ok, "arm_timeout_s: 30", "arm_timeout_s: 0")), "no error");
  EXPECT_NE(robot_error(replaced(ok, "cpu_dma_latency_us: 0 ", "cpu_dma_latency_us: -2 "))
                .find("rt.cpu_dma_latency_us: must be within -1..2000000000, got -2"),
            std::string::npos);
  EXPECT_NE(robot_error("robot: [1, 2").find("not valid YAML"), std::string::npos);
  const std::string sim = text_of(kSimulationFile);
  EXPECT_NE(simulation_error(replaced(sim, "backlash_model: sandwich", "backlash_model: rubber"))
                .find("simulation.backlash_model: must be one of none, hysteresis, sandwich, got "
                      "'rubber'"),
            std::string::npos);
  EXPECT_NE(simulation_error(replaced(sim, "physics_rate_hz: 20000", "physics_rate_hz: 15500"))
                .find("simulation.physics_rate_hz: must be a whole multiple"),
            std::string::npos);
}

// Found by fuzz/fuzz_config (its input is kept in fuzz/corpus/config/): an overlay whose map
// contains itself used to merge without end, a stack overflow instead of a message.
TEST(Config, AnOverlayWhoseMapContainsItselfIsRefusedByName) {
  const std::string dir = ::testing::TempDir();
  const std::string overlay = dir + "/self-alias.yaml";
  std::ofstream(overlay) << "robot: &loop\n  again: *loop\n";
  const std::string e = error_of([&] { (void)load_config({overlay, overlay}); });
  EXPECT_NE(e.find("self-alias.yaml: robot.again"), std::string::npos) << e;
  EXPECT_NE(e.find("a map that contains itself"), std::string::npos) << e;
}

// Found by fuzz/fuzz_config (fuzz/corpus/config/crash-alias-that-an-overlay-replaces-by-a-scalar):
// a robot file whose map contains itself, and an overlay that replaces that map's alias by a
// scalar, threw yaml-cpp's BadSubscript out of the merge instead of a ConfigError.
TEST(Config, AnOverlayThatTurnsASelfAliasedMapIntoAScalarIsRefusedByName) {
  const std::string dir = ::testing::TempDir();
  const std::string robot = dir + "/self-alias-robot.yaml";
  const std::string overlay = dir + "/scalar-overlay.yaml";
  std::ofstream(robot) << "robot: &loop\n  again: *loop\n";
  std::ofstream(overlay) << "robot:\n  again: a scalar\n  gear_ratio: 3\n";
  const std::string e = error_of([&] { (void)load_config({robot, overlay}); });
  EXPECT_NE(e.find("scalar-overlay.yaml: cannot be merged over the files before it"),
            std::string::npos)
      << e;
}

TEST(Config, EveryMistakeOfAFileIsReportedAtOnce) {
  std::string text = text_of(kRobotFile);
  text = replaced(text, "gear_ratio: 18", "gear_ratio: 0");
  text = replaced(text, "priority: 80", "priority: 100");
  text = replaced(text, "  spi: spidev", "  spi: usb");
  try {
    (void)parse_config(text, kRobotFile);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.problems().size(), 3u) << e.what();
    EXPECT_NE(e.problems()[0].find("robot.gear_ratio"), std::string::npos);
    EXPECT_NE(e.problems()[1].find("devices.encoder.spi"), std::string::npos);
    EXPECT_NE(e.problems()[2].find("rt.priority"), std::string::npos);
  }
}

TEST(Config, TheRobotFileHoldsNothingOfTheSimulator) {
  const std::string ok = text_of(kRobotFile);
  for (const char* section : {"power_stage", "sensors", "simulation"}) {
    EXPECT_NE(
        robot_error(ok + section + ":\n  x: 1\n").find(std::string(section) + ": unknown key"),
        std::string::npos)
        << section;
  }
  EXPECT_NE(robot_error(replaced(ok, "    status5_rate_hz: 10",
                                 "    status5_rate_hz: 10\n    firmware_timeout_s: 1.0"))
                .find("devices.motors.firmware_timeout_s: unknown key"),
            std::string::npos)
      << "the VESC firmware's behaviour is the simulation file's";
}

TEST(Config, TelemetrySettingsThatCannotWorkAreRefused) {
  const std::string ok = text_of(kRobotFile);
  const Config c = load_config(kRobotFile);
  EXPECT_FALSE(c.telemetry.commands_enabled) << "commands are off unless enabled";
  EXPECT_NE(c.telemetry.cyclone_config.find("cyclonedds-loopback.xml"), std::string::npos);
  EXPECT_EQ(c.telemetry.cyclone_config.front(), '/') << "resolved beside the robot's file";
  EXPECT_NE(robot_error(replaced(ok, "publisher_priority: 10", "publisher_priority: 80"))
                .find("telemetry.publisher_priority: must be below rt.priority"),
            std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "start_armed: true", "start_armed: false"))
                .find("telemetry.commands.start_armed: false needs"),
            std::string::npos)
      << "nothing could ever arm it";
  EXPECT_NE(robot_error(replaced(ok, "state_decimation: 1", "state_decimation: 0"))
                .find("telemetry.state_decimation: must be within 1..1000"),
            std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "  enabled: true                  # false: no DDS",
                                 "  enabled: yes                   # false: no DDS"))
                .find("telemetry.enabled: must be true or false"),
            std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "cyclonedds-loopback.xml", "no-such.xml"))
                .find("telemetry.cyclone_config: no such file"),
            std::string::npos);
}

using test::EnvironmentVariable;

// DDS Security is one choice with one identity: balancerd's enclave, and only with security: dds.
TEST(Config, DdsSecurityTakesAnEnclaveFolderAndNothingElse) {
  const std::string ok = text_of(kRobotFile);
  EXPECT_FALSE(load_config(kRobotFile).telemetry.dds_security) << "the shipped file is plain";
  const std::string dds = replaced(ok, "security: plain", "security: dds");
  EXPECT_NE(robot_error(dds).find("telemetry.enclave: security: dds needs the folder"),
            std::string::npos);
  const std::string enclave = ::testing::TempDir() + "config-enclave";
  std::filesystem::create_directories(enclave);
  const Config c = parse_config(replaced(dds, "enclave: \"\"", "enclave: " + enclave), kRobotFile);
  EXPECT_TRUE(c.telemetry.dds_security);
  EXPECT_EQ(c.telemetry.enclave, enclave);
  EXPECT_EQ(
      parse_config(replaced(dds, "enclave: \"\"", "enclave: ."), kRobotFile).telemetry.enclave,
      BALANCER_CONFIG_DIR "/.")
      << "relative to the file that names it";
  EXPECT_NE(robot_error(replaced(dds, "enclave: \"\"", "enclave: /no/such/enclave"))
                .find("telemetry.enclave: no such folder: /no/such/enclave"),
            std::string::npos);
  EXPECT_NE(robot_error(replaced(ok, "enclave: \"\"", "enclave: " + enclave))
                .find("telemetry.enclave: is used only with security: dds"),
            std::string::npos)
      << "an identity that would silently not be used";
  const std::string with_enclave = replaced(dds, "enclave: \"\"", "enclave: " + enclave);
  EXPECT_NE(robot_error(replaced(with_enclave, "domain_id: 0", "domain_id: 231"))
                .find("telemetry.domain_id: must be at most 230 with security: dds"),
            std::string::npos);
  const std::string cyclone = ::testing::TempDir() + "config-secured-cyclone.xml";
  std::ofstream(cyclone) << "<CycloneDDS><Domain><Security></Security></Domain></CycloneDDS>\n";
  for (const std::string& text : {with_enclave, ok}) {
    EXPECT_NE(robot_error(replaced(text, "../dds_idl/cyclonedds-loopback.xml", cyclone))
                  .find("telemetry.cyclone_config: has a <Security> section of its own"),
              std::string::npos)
        << "one place for the identity, also when the robot's file says plain";
  }
  const std::string commented = ::testing::TempDir() + "config-commented-cyclone.xml";
  std::ofstream(commented) << "<CycloneDDS><!-- no <Security> here --><Domain/></CycloneDDS>\n";
  EXPECT_EQ(robot_error(replaced(ok, "../dds_idl/cyclonedds-loopback.xml", commented)), "no error");
  const std::string lowercase = ::testing::TempDir() + "config-lowercase-cyclone.xml";
  std::ofstream(lowercase) << "<cyclonedds><domain><security/></domain></cyclonedds>\n";
  EXPECT_NE(robot_error(replaced(ok, "../dds_idl/cyclonedds-loopback.xml", lowercase))
                .find("telemetry.cyclone_config: has a <Security> section of its own"),
            std::string::npos)
      << "Cyclone matches names whatever their case";

  // With cyclone_config "", Cyclone reads CYCLONEDDS_URI: its files and inline XML are checked.
  const EnvironmentVariable env("CYCLONEDDS_URI");
  const std::string from_env = replaced(ok, "../dds_idl/cyclonedds-loopback.xml", "\"\"");
  const char* const kFromEnv = "telemetry.cyclone_config: is \"\", so Cyclone reads CYCLONEDDS_URI";
  for (const std::string& uri :
       {"file://" + commented + ",file://" + cyclone, commented + ", " + cyclone,
        "file://" + commented + ",<Tracing/>,file://" + lowercase,
        std::string("<CycloneDDS><Domain><Security/></Domain></CycloneDDS>"),
        "file://" + commented + ",<Domain><Se><Authentication/></Se></Domain>"}) {
    env.set(uri);
    EXPECT_NE(robot_error(from_env).find(kFromEnv), std::string::npos) << uri;
  }
  for (const std::string& uri : {"file://" + commented, std::string("<CycloneDDS/>"),
                                 "<Domain><SharedMemory/></Domain>,file://" + commented}) {
    env.set(uri);
    EXPECT_EQ(robot_error(from_env), "no error") << uri;
  }
  env.set("file://" + cyclone);
  EXPECT_EQ(robot_error(ok), "no error") << "a file named in the config replaces the variable";
  EXPECT_EQ(robot_error(replaced(from_env, "enabled: true                  # false: no DDS",
                                 "enabled: false                 # false: no DDS")),
            "no error")
      << "without telemetry Cyclone never reads it";
}

// Later files replace an earlier one's keys (config/lockstep.yaml over the robot's file).
TEST(Config, AnOverlayReplacesKeysAndMessagesNameEveryFile) {
  const Config wall = load_config(kRobotFile);
  EXPECT_EQ(wall.rt.clock, "wall") << "a robot's file runs on the wall clock";
  const Config sim = load_config({kRobotFile, BALANCER_CONFIG_DIR "/lockstep.yaml"});
  EXPECT_EQ(sim.rt.clock, "simulation");
  EXPECT_EQ(sim.rt.priority, wall.rt.priority) << "keys the overlay does not name stay";
  EXPECT_EQ(sim.telemetry.cyclone_config, wall.telemetry.cyclone_config)
      << "a path stays relative to the file that set it";
  EXPECT_EQ(sim.source, kRobotFile + " + " BALANCER_CONFIG_DIR "/lockstep.yaml");
  const std::string dir = ::testing::TempDir();
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + name) << text;
    return dir + name;
  };
  const std::string bad = write("overlay-bad.yaml", "rt:\n  clock: sundial\n");
  try {
    (void)load_config({kRobotFile, bad});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(kRobotFile + " + " + bad +
                                         ": rt.clock: must be one of "
                                         "wall, simulation"),
              std::string::npos)
        << e.what();
  }
  const std::string typo = write("overlay-typo.yaml", "rt:\n  clok: simulation\n");
  EXPECT_THROW((void)load_config({kRobotFile, typo}), ConfigError) << "rt.clok: unknown key";
  const std::string list = write("overlay-list.yaml", "- rt\n");
  EXPECT_THROW((void)load_config({kRobotFile, list}), ConfigError) << "not a map";
}

TEST(Config, MissingFileIsNamed) {
  try {
    (void)load_config("/nonexistent/robot.yaml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.yaml: cannot open"),
              std::string::npos);
  }
}

TEST(Config, ControllerNames) {
  for (const auto k : kAllControllers) EXPECT_EQ(parse_controller(to_string(k)), k);
  EXPECT_THROW((void)parse_controller("mpc"), std::invalid_argument);
}

// --- Every key of every shipped file, mutated -------------------------------------------------

using Path = std::vector<std::string>;

std::string dotted(const Path& p) {
  std::string s;
  for (const std::string& k : p) s += (s.empty() ? "" : ".") + k;
  return s;
}

void collect_keys(const YAML::Node& map, Path at, std::vector<Path>& out) {
  for (const auto& kv : map) {
    Path p = at;
    p.push_back(kv.first.Scalar());
    out.push_back(p);
    if (kv.second.IsMap()) collect_keys(kv.second, p, out);
  }
}

// The node at `p` of a deep copy of `root`, changed by `change(parent, key)`.
std::string mutated(const YAML::Node& root, const Path& p,
                    const std::function<void(YAML::Node&, const std::string&)>& change) {
  YAML::Node copy = YAML::Clone(root);
  YAML::Node parent = copy;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) parent.reset(parent[p[i]]);
  change(parent, p.back());
  YAML::Emitter out;
  out << copy;
  return out.c_str();
}

struct Mutation {
  std::string name;
  std::function<void(YAML::Node&, const std::string&)> change;
  std::string expected_key_suffix;  ///< the key the message must name, after the dotted path
};

std::vector<Mutation> mutations_of(const YAML::Node& value) {
  const auto set = [](const std::string& v) {
    return [v](YAML::Node& parent, const std::string& key) { parent[key] = v; };
  };
  std::vector<Mutation> m = {
      {"missing", [](YAML::Node& parent, const std::string& key) { parent.remove(key); }, ""},
      {"unknown sibling",
       [](YAML::Node& parent, const std::string& key) {
         parent[key + "_unknown"] = YAML::Clone(parent[key]);
       },
       "_unknown"},
  };
  if (value.IsMap()) {
    m.push_back({"a scalar for a map", set("1"), ""});
    return m;
  }
  m.push_back({"a map for a value",
               [](YAML::Node& parent, const std::string& key) {
                 YAML::Node map(YAML::NodeType::Map);
                 map["x"] = 1;
                 parent[key] = map;
               },
               ""});
  m.push_back({"a list for a value",
               [](YAML::Node& parent, const std::string& key) {
                 YAML::Node list(YAML::NodeType::Sequence);
                 list.push_back(1);
                 parent[key] = list;
               },
               ""});
  double x = 0.0;
  if (YAML::convert<double>::decode(value, x)) {
    m.push_back({"NaN", set(".nan"), ""});
    m.push_back({"infinity", set(".inf"), ""});
    m.push_back({"far above any range", set("1e300"), ""});
    m.push_back({"far below any range", set("-1e300"), ""});
    m.push_back({"text for a number", set("twelve"), ""});
  } else {
    m.push_back({"300 characters", set(std::string(300, 'x')), ""});
  }
  return m;
}

struct ShippedFile {
  std::string path;
  std::function<std::string(const std::string&)> error_of;
};

TEST(ConfigMutation, EveryKeyOfEveryShippedFileRejectsEveryMutationByName) {
  const std::vector<ShippedFile> files = {{kRobotFile, robot_error},
                                          {kSimulationFile, simulation_error},
                                          {kBallScrewFile, ball_screw_error}};
  std::size_t tried = 0;
  for (const ShippedFile& f : files) {
    const YAML::Node root = YAML::LoadFile(f.path);
    ASSERT_EQ(f.error_of(text_of(f.path)), "no error") << f.path;
    std::vector<Path> keys;
    collect_keys(root, {}, keys);
    ASSERT_GT(keys.size(), 10u) << f.path;
    for (const Path& key : keys) {
      YAML::Node value = root;
      for (const std::string& k : key) value.reset(value[k]);
      for (const Mutation& m : mutations_of(value)) {
        ++tried;
        const std::string error = f.error_of(mutated(root, key, m.change));
        const std::string named = f.path + ": " + dotted(key) + m.expected_key_suffix + ": ";
        EXPECT_NE(error.find(named), std::string::npos)
            << m.name << " of " << dotted(key) << " in " << f.path << ": " << error;
      }
    }
  }
  std::cout << tried << " mutations of the shipped files, each rejected by name\n";
  EXPECT_GT(tried, 700u);
}

// --- The layers --------------------------------------------------------------------------------

// Where each public header of the tree is: "balancer/x/y.hpp" -> its file under some include/.
std::map<std::string, std::filesystem::path> public_headers() {
  const std::filesystem::path root = BALANCER_SOURCE_DIR;
  std::map<std::string, std::filesystem::path> out;
  for (const std::string& f : balancer::test::tree_files(root)) {
    const std::size_t at = f.find("include/balancer/");
    if (at != std::string::npos) out[f.substr(at + 8)] = root / f;
  }
  return out;
}

// Every project header a file includes, transitively ("balancer/LAYER/..." and local "x.hpp").
void include_closure(const std::filesystem::path& file, std::set<std::string>& seen) {
  static const std::map<std::string, std::filesystem::path> headers = public_headers();
  if (!seen.insert(file.lexically_normal().string()).second) return;
  std::ifstream in(file);
  ASSERT_TRUE(in) << file;
  std::string line;
  while (std::getline(in, line)) {
    const auto open = line.find("#include \"");
    if (open != 0) continue;
    const std::string name = line.substr(10, line.find('"', 10) - 10);
    if (name.rfind("balancer/", 0) == 0) {
      if (const auto h = headers.find(name); h != headers.end()) {
        include_closure(h->second, seen);
      } else {
        ASSERT_EQ(name, "balancer/dds/msg_definitions.hpp") << file << ": no such header";
        seen.insert("(generated) " + name);  // the .msg files' text, generated in the build
      }
    } else if (std::filesystem::exists(file.parent_path() / name)) {
      include_closure(file.parent_path() / name, seen);
    } else {
      ASSERT_EQ(name, "balancer.h") << file << ": no such header";
      seen.insert("(generated) " + name);  // idlc's types of the generated balancer.idl
    }
  }
}

TEST(ConfigLayers, TheDaemonAndItsConfigIncludeNoSimulatorHeader) {
  const std::filesystem::path root = BALANCER_SOURCE_DIR;
  std::vector<std::filesystem::path> daemon = {root / "config/src/config.cpp",
                                               root / "config/src/yaml_section.cpp"};
  for (const auto& e : std::filesystem::recursive_directory_iterator(root / "rt")) {
    const std::string ext = e.path().extension().string();
    if (e.is_regular_file() && (ext == ".cpp" || ext == ".hpp")) daemon.push_back(e.path());
  }
  std::set<std::string> closure;
  for (const auto& f : daemon) include_closure(f, closure);
  EXPECT_GT(closure.size(), 40u) << "the walk found the daemon's headers";
  EXPECT_TRUE(closure.contains((root / "config/include/balancer/config/config.hpp").string()));
  EXPECT_TRUE(closure.contains((root / "dds_idl/include/balancer/dds/dds.hpp").string()));
  for (const std::string& f : closure) {
    EXPECT_EQ(f.find("/sim/"), std::string::npos) << f;
    EXPECT_EQ(f.find("/lab/"), std::string::npos) << f;
    EXPECT_EQ(f.find("simulation_file"), std::string::npos) << f;
  }
}

}  // namespace
}  // namespace balancer
