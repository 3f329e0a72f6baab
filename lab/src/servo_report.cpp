#include "balancer/lab/servo_report.hpp"

#include <cmath>
#include <fstream>
#include <stdexcept>

#include "balancer/lab/report.hpp"
#include "balancer/servo/frequency_analysis.hpp"

namespace balancer {
namespace {

std::ofstream open_data(const std::filesystem::path& file) {
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file);
  if (!out) throw std::runtime_error(file.string() + ": cannot write");
  out.precision(10);
  return out;
}

}  // namespace

void plot_step_responses(const std::filesystem::path& png, const std::string& title,
                         const std::vector<LabelledTrace>& traces) {
  std::filesystem::path base = png;
  base.replace_extension();
  std::ofstream gp = open_data(base.string() + ".gp");
  gp << "set terminal pngcairo size 1000,600\nset output '" << png.string() << "'\n"
     << "set title '" << title << "'\nset xlabel 't (s)'\nset ylabel 'y'\nset grid\n"
     << "set key bottom right\nset datafile separator ','\nplot ";
  for (std::size_t i = 0; i < traces.size(); ++i) {
    const std::string data = base.string() + "-" + std::to_string(i) + ".csv";
    std::ofstream out = open_data(data);
    const ServoTrace& tr = traces[i].trace;
    for (std::size_t k = 0; k < tr.t.size(); ++k) out << tr.t[k] << ',' << tr.y_true[k] << '\n';
    gp << (i ? ", " : "") << "'" << data << "' using 1:2 with lines title '" << traces[i].label
       << "'";
  }
  if (!traces.empty()) {
    gp << ", " << traces.front().trace.r.front() << " with lines dashtype 2 lc 'black' title "
       << "'setpoint'";
  }
  gp << '\n';
  gp.close();
  run_gnuplot(base.string() + ".gp");
}

void plot_nyquist(const std::filesystem::path& png, const std::string& title,
                  const TransferFunction& g, const PidParams& pid, double deadband) {
  std::filesystem::path base = png;
  base.replace_extension();
  const std::string loop = base.string() + "-loop.csv";
  const std::string locus = base.string() + "-locus.csv";
  const std::string marks = base.string() + "-cycles.csv";
  {
    std::ofstream out = open_data(loop);
    for (double w = 1e-3; w <= 1e2; w *= std::pow(10.0, 1.0 / 400.0)) {
      const auto l = g.at_frequency(w) * pid_at_frequency(pid, w);
      out << l.real() << ',' << l.imag() << '\n';
    }
  }
  {
    std::ofstream out = open_data(locus);
    for (double x = 1.999; x > 1e-3; x *= 0.98) {  // x = d/a: a from just above d/2 to 1000 d
      const auto n = -1.0 / backlash_describing_function(x, 1.0);
      out << n.real() << ',' << n.imag() << '\n';
    }
  }
  const std::vector<LimitCycle> cycles = predict_limit_cycles(g, pid, deadband);
  {
    std::ofstream out = open_data(marks);
    for (const LimitCycle& c : cycles) {
      const auto l = g.at_frequency(c.w_rad_s) * pid_at_frequency(pid, c.w_rad_s);
      out << l.real() << ',' << l.imag() << '\n';
    }
  }
  std::ofstream gp = open_data(base.string() + ".gp");
  gp << "set terminal pngcairo size 800,700\nset output '" << png.string() << "'\n"
     << "set title '" << title << "'\nset xlabel 'Re'\nset ylabel 'Im'\nset grid\n"
     << "set xrange [-6:2]\nset yrange [-6:2]\nset size ratio -1\nset key bottom left\n"
     << "set datafile separator ','\n"
     << "plot '" << loop << "' using 1:2 with lines lw 2 title 'G(jw) C(jw)', '" << locus
     << "' using 1:2 with lines lw 2 dashtype 2 title '-1/N(a) (backlash)', ";
  if (!cycles.empty()) {
    gp << "'" << marks << "' using 1:2 with points pt 7 ps 2 title 'predicted limit cycle', ";
  }
  gp << "'-' with points pt 3 ps 2 lc 'black' title '-1'\n-1,0\ne\n";
  gp.close();
  run_gnuplot(base.string() + ".gp");
}

}  // namespace balancer
