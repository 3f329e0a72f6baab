#include "balancer/config/ball_screw_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <numbers>

#include "yaml_section.hpp"

namespace balancer {
namespace {

using yaml_section::Problems;
using yaml_section::Section;

BallScrewParams read_ball_screw(const YAML::Node& root, const std::string& source) {
  Problems problems(source);
  Section top(root, "", problems);
  BallScrewParams p;
  Section m = top.section("motor");
  p.resistance_ohm = m.number("resistance_ohm", 1e-3, 1e3);
  p.inductance_H = m.number("inductance_H", 1e-7, 1.0);
  p.torque_constant_Nm_per_A = m.number("torque_constant_Nm_per_A", 1e-4, 10.0);
  p.back_emf_V_s_per_rad = m.number("back_emf_V_s_per_rad", 1e-4, 10.0);
  p.rotor_inertia_kgm2 = m.number("rotor_inertia_kgm2", 1e-9, 1.0);
  p.motor_viscous_Nm_s_per_rad = m.number("viscous_Nm_s_per_rad", 0.0, 1.0);
  p.supply_V = m.number("supply_V", 1.0, 1000.0);
  m.finish();
  Section sc = top.section("screw");
  p.lead_m = sc.number("lead_m", 1e-4, 0.1);
  const double d = sc.number("diameter_m", 1e-3, 0.5);
  const double len = sc.number("length_m", 1e-2, 10.0);
  const double rho = sc.number("density_kg_per_m3", 100.0, 25000.0);
  const double e = sc.number("youngs_modulus_Pa", 1e8, 1e12);
  const double zeta = sc.number("contact_damping_ratio", 0.0, 10.0);
  p.backlash_m = sc.number("backlash_m", 0.0, 1e-2);
  sc.finish();
  const double area = std::numbers::pi * d * d / 4.0;
  const double screw_mass = rho * area * len;
  p.screw_inertia_kgm2 = 0.5 * screw_mass * (d / 2.0) * (d / 2.0);
  p.axial_stiffness_N_per_m = e * area / len;
  Section t = top.section("table");
  p.table_mass_kg = t.number("mass_kg", 1e-3, 1e4);
  p.table_viscous_N_s_per_m = t.number("viscous_N_s_per_m", 0.0, 1e6);
  t.finish();
  // Contact damping from the ratio of the nut-table mode: motor side reflected to the table.
  const double to_rot = 2.0 * std::numbers::pi / p.lead_m;
  const double m_motor = (p.rotor_inertia_kgm2 + p.screw_inertia_kgm2) * to_rot * to_rot;
  const double m_reduced = m_motor * p.table_mass_kg / (m_motor + p.table_mass_kg);
  p.contact_damping_N_s_per_m = 2.0 * zeta * std::sqrt(p.axial_stiffness_N_per_m * m_reduced);
  Section me = top.section("measurement");
  p.period_s = me.number("period_s", 1e-6, 0.1);
  p.substeps = static_cast<int>(me.integer("substeps", 1, 10000));
  p.encoder_resolution_m = me.number("scale_resolution_m", 0.0, 1e-3);
  p.noise_std_m = me.number("noise_std_m", 0.0, 1e-3);
  me.finish();
  top.finish();
  problems.throw_if_any();
  return p;
}

}  // namespace

BallScrewParams load_ball_screw(const std::string& path) {
  return read_ball_screw(yaml_section::load_yaml(path, "ball-screw"), path);
}

BallScrewParams parse_ball_screw(const std::string& yaml_text, const std::string& source) {
  return read_ball_screw(yaml_section::parse_yaml(yaml_text, source), source);
}

}  // namespace balancer
