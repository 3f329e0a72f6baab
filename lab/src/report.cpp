#include "balancer/lab/report.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "balancer/signal/spectrum.hpp"

namespace balancer {
namespace {

template <typename M>
nlohmann::json rows(const M& m) {
  nlohmann::json out = nlohmann::json::array();
  for (int i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (int j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    out.push_back(row);
  }
  return out;
}

std::ofstream open_for_writing(const std::filesystem::path& file) {
  std::ofstream out(file);
  if (!out) throw std::runtime_error(file.string() + ": cannot open for writing");
  out.precision(9);
  return out;
}

const char* law_name(ControlLaw l) {
  switch (l) {
    case ControlLaw::kLqr:
      return "lqr";
    case ControlLaw::kPid:
      return "pid";
    case ControlLaw::kBacklash:
      return "backlash";
    case ControlLaw::kBlended:
      return "blended";
  }
  return "?";
}

void write_spectrum_csv(const std::filesystem::path& file, const RunResult& r, double from_s,
                        double fs) {
  std::vector<double> tilt;
  std::vector<double> rate;
  for (const auto& s : r.trace) {
    if (s.t_s < from_s) continue;
    tilt.push_back(s.tilt_rad);
    rate.push_back(s.tilt_rate_rad_s);
  }
  std::ofstream out = open_for_writing(file);
  out << "frequency_hz,tilt_db,tilt_rate_db\n";
  if (tilt.size() < 4) return;
  const Spectrum a = amplitude_spectrum(tilt, fs);
  const Spectrum b = amplitude_spectrum(rate, fs);
  for (std::size_t k = 1; k < a.frequency_hz.size(); ++k) {
    out << a.frequency_hz[k] << ',' << 20.0 * std::log10(a.amplitude[k] + 1e-12) << ','
        << 20.0 * std::log10(b.amplitude[k] + 1e-12) << '\n';
  }
}

}  // namespace

void run_gnuplot(const std::filesystem::path& script) {
  const std::string cmd = "gnuplot '" + script.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    throw std::runtime_error("gnuplot failed on " + script.string() +
                             " (is gnuplot installed? scripts/setup installs gnuplot-nox)");
  }
}

nlohmann::json to_json(const LqrDesign& d) {
  nlohmann::json j;
  j["dt"] = d.period_s;
  j["A"] = rows(d.discrete.A);
  j["B"] = rows(d.discrete.B);
  j["Q"] = rows(d.Q);
  j["R"] = nlohmann::json::array({nlohmann::json::array({d.R})});
  j["K"] = rows(d.K);
  nlohmann::json ev = nlohmann::json::array();
  for (int i = 0; i < d.closed_loop_eigenvalues.size(); ++i) {
    ev.push_back({d.closed_loop_eigenvalues[i].real(), d.closed_loop_eigenvalues[i].imag()});
  }
  j["closed_loop_eigenvalues"] = ev;
  j["state"] = {"tilt_rad", "tilt_rate_rad_s", "wheel_rad", "wheel_rate_rad_s"};
  j["input"] = "armature_voltage_V";
  j["riccati_relative_residual"] = d.riccati_relative_residual;
  return j;
}

nlohmann::json to_json(const RunMetrics& m) {
  auto finite = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  return {{"controller", m.controller},
          {"fell", m.fell},
          {"steady_from_s", m.steady_from_s},
          {"tilt_p2p_rad", finite(m.tilt_p2p_rad)},
          {"tilt_rms_rad", m.tilt_rms_rad},
          {"rate_rms_rad_s", m.rate_rms_rad_s},
          {"resonance_hz", m.resonance_hz},
          {"resonance_amplitude_db", finite(m.resonance_amplitude_db)},
          {"band_30_40hz_db", finite(m.band_30_40hz_db)},
          {"backlash_mode_fraction", m.backlash_mode_fraction},
          {"gap_open_fraction", m.gap_open_fraction},
          {"control_rms_v", m.control_rms_v},
          {"wheel_p2p_rad", m.wheel_p2p_rad},
          {"gear_contacts_per_s", m.gear_contacts_per_s},
          {"contact_speed_median_rad_s", m.contact_speed_median_rad_s},
          {"contact_speed_max_rad_s", m.contact_speed_max_rad_s},
          {"sim_speed_x_realtime", m.sim_speed_x_realtime}};
}

std::string metrics_table(const std::vector<RunMetrics>& runs) {
  std::ostringstream t;
  char line[256];
  std::snprintf(line, sizeof line,
                "%-10s %-5s %9s %9s %10s %8s %8s %9s %8s %8s %9s %10s %10s %9s\n", "controller",
                "fell", "p2p[rad]", "rms[rad]", "rate[r/s]", "res[Hz]", "res[dB]", "30-40[dB]",
                "backlash", "V_rms", "impacts/s", "v_imp[r/s]", "wheel[rad]", "x_realtm");
  t << line;
  for (const auto& m : runs) {
    std::snprintf(
        line, sizeof line,
        "%-10s %-5s %9.4f %9.4f %10.4f %8.2f %8.2f %9.2f %8.3f %8.3f %9.1f %10.2f %10.2f %9.0f\n",
        m.controller.c_str(), m.fell ? "yes" : "no", m.tilt_p2p_rad, m.tilt_rms_rad,
        m.rate_rms_rad_s, m.resonance_hz, m.resonance_amplitude_db, m.band_30_40hz_db,
        m.backlash_mode_fraction, m.control_rms_v, m.gear_contacts_per_s,
        m.contact_speed_median_rad_s, m.wheel_p2p_rad, m.sim_speed_x_realtime);
    t << line;
  }
  return t.str();
}

void write_trace_csv(const std::filesystem::path& file, const RunResult& r) {
  std::ofstream out = open_for_writing(file);
  out << "t_s,tilt_rad,tilt_rate_rad_s,wheel_rad,wheel_rate_rad_s,motor_rad,gear_deflection_rad,"
         "gap_open,current_A,disturbance_Nm,est_tilt_rad,est_tilt_rate_rad_s,est_backlash_mode,"
         "est_backlash_rad,voltage_cmd_V,voltage_applied_V,backlash_weight,law,gear_contacts,"
         "gear_contact_speed_rad_s\n";
  for (const auto& s : r.trace) {
    out << s.t_s << ',' << s.tilt_rad << ',' << s.tilt_rate_rad_s << ',' << s.wheel_rad << ','
        << s.wheel_rate_rad_s << ',' << s.motor_rad << ',' << s.gear_deflection_rad << ','
        << (s.gap_open ? 1 : 0) << ',' << s.current_A << ',' << s.disturbance_Nm << ','
        << s.est_tilt_rad << ',' << s.est_tilt_rate_rad_s << ',' << (s.est_backlash_mode ? 1 : 0)
        << ',' << s.est_backlash_rad << ',' << s.voltage_cmd_V << ',' << s.voltage_applied_V << ','
        << s.backlash_weight << ',' << law_name(s.law) << ',' << s.gear_contacts << ','
        << s.gear_contact_speed_rad_s << '\n';
  }
  if (!out) throw std::runtime_error(file.string() + ": write failed");
}

void plot_runs(const std::filesystem::path& dir, const std::vector<std::string>& names,
               const std::vector<RunResult>& runs, double from_s, double fs) {
  std::filesystem::create_directories(dir);
  const std::filesystem::path data = dir / "data";
  std::filesystem::create_directories(data);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    write_trace_csv(data / (names[i] + ".csv"), runs[i]);
    write_spectrum_csv(data / (names[i] + "-fft.csv"), runs[i], from_s, fs);
  }
  const std::filesystem::path script = data / "figures.gp";
  {
    std::ofstream gp = open_for_writing(script);
    gp << "set datafile separator ','\nset key top right\nset grid\n";
    auto panel = [&](const std::vector<std::size_t>& which, const std::string& title) {
      gp << "set multiplot layout 2,2 title '" << title << "'\n";
      const char* what[4][4] = {{"tilt (rad)", "time (s)", "1", "2"},
                                {"tilt rate (rad/s)", "time (s)", "1", "3"},
                                {"FFT of tilt (dB re 1 rad)", "frequency (Hz)", "1", "2"},
                                {"FFT of tilt rate (dB re 1 rad/s)", "frequency (Hz)", "1", "3"}};
      for (int p = 0; p < 4; ++p) {
        gp << "set title '" << what[p][0] << "'\nset xlabel '" << what[p][1] << "'\n";
        gp << (p >= 2 ? "set xrange [0:100]\n" : "set xrange [*:*]\n");
        gp << "plot ";
        for (std::size_t n = 0; n < which.size(); ++n) {
          const std::string& name = names[which[n]];
          const std::string file = (data / (name + (p >= 2 ? "-fft.csv" : ".csv"))).string();
          gp << (n ? ", " : "") << "'" << file << "' every ::1 using " << what[p][2] << ':'
             << what[p][3] << " with lines title '" << name << "'";
        }
        gp << "\n";
      }
      gp << "unset multiplot\n";
    };
    for (std::size_t i = 0; i < runs.size(); ++i) {
      gp << "set terminal pngcairo size 1200,800\nset output '"
         << (dir / (names[i] + ".png")).string() << "'\n";
      panel({i}, names[i]);
    }
    std::vector<std::size_t> all(runs.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
    gp << "set terminal pngcairo size 1400,900\nset output '" << (dir / "overlay.png").string()
       << "'\n";
    panel(all, "all controllers");
    gp << "unset output\n";
  }
  run_gnuplot(script);
}

void plot_beside(const std::filesystem::path& png, const std::string& title,
                 const std::vector<std::string>& names, const std::vector<RunResult>& runs,
                 double from_s, double fs, double zoom_from_s) {
  const std::filesystem::path data = png.parent_path() / "data";
  std::filesystem::create_directories(data);
  const std::string stem = png.stem().string();
  for (std::size_t i = 0; i < runs.size(); ++i) {
    write_trace_csv(data / (stem + "-" + names[i] + ".csv"), runs[i]);
    write_spectrum_csv(data / (stem + "-" + names[i] + "-fft.csv"), runs[i], from_s, fs);
  }
  const std::filesystem::path script = data / (stem + ".gp");
  {
    std::ofstream gp = open_for_writing(script);
    gp << "set datafile separator ','\nset key top right\nset grid\n"
       << "set terminal pngcairo size 1400,900\nset output '" << png.string() << "'\n"
       << "set multiplot layout 2,2 title '" << title << "'\n";
    // title, x label, x range, file suffix, columns (trace: 2 tilt, 16 applied voltage)
    const char* panels[4][5] = {
        {"tilt (rad)", "time (s)", "[*:*]", ".csv", "1:2"},
        {"applied voltage (V)", "time (s)", "[*:*]", ".csv", "1:16"},
        {"applied voltage (V), 0.3 s", "time (s)", "zoom", ".csv", "1:16"},
        {"FFT of tilt rate (dB re 1 rad/s)", "frequency (Hz)", "[0:100]", "-fft.csv", "1:3"}};
    for (const auto& p : panels) {
      gp << "set title '" << p[0] << "'\nset xlabel '" << p[1] << "'\nset xrange ";
      if (std::string(p[2]) == "zoom") {
        gp << '[' << zoom_from_s << ':' << zoom_from_s + 0.3 << "]\n";
      } else {
        gp << p[2] << "\n";
      }
      gp << "plot ";
      for (std::size_t i = 0; i < names.size(); ++i) {
        gp << (i ? ", " : "") << "'" << (data / (stem + "-" + names[i] + p[3])).string()
           << "' every ::1 using " << p[4] << " with lines title '" << names[i] << "'";
      }
      gp << "\n";
    }
    gp << "unset multiplot\nunset output\n";
  }
  run_gnuplot(script);
}

}  // namespace balancer
