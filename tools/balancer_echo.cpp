// balancer-echo: print, record and count balancerd's DDS telemetry; send it commands.
#include <CLI/CLI.hpp>

#include <charconv>
#include <chrono>
#include <csignal>
#include <cstring>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <thread>
#include <type_traits>

#include "balancer/dds/fields.hpp"
#include "balancer/rt/telemetry/mcap_recorder.hpp"

namespace {

using namespace std::chrono_literals;
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop = true;
}

// Numbers with std::to_chars (shortest form that reads back exactly, no locale): a 1 kHz
// recorder spends most of its time formatting, and ostream's << is several times slower.
template <typename V>
void put(std::ostream& o, const V& v) {
  if constexpr (std::is_same_v<V, bool>) {
    o << (v ? "true" : "false");
  } else if constexpr (std::is_same_v<V, std::string>) {
    o << '"' << v << '"';
  } else {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    o.write(buf, r.ptr - buf);
  }
}

struct Options {
  std::string topic = "state";
  long count = 0;
  double duration_s = 0.0;
  std::string csv;
  bool stats = false;
  bool quiet = false;
  int domain = 0;
  std::string cyclone_config;
  std::string enclave;
  std::string send;
  double timeout_s = 10.0;
  std::string mcap;
};

template <typename T>
int echo(const Options& o, const balancer::dds::Participant& p, const dds_topic_descriptor_t* type,
         const char* topic, const balancer::dds::Qos& q) {
  std::optional<balancer::dds::Reader<T>> reader;
  reader.emplace(p, type, topic, q);
  bool best_effort = !q.reliable;
  std::ofstream csv;
  if (!o.csv.empty()) {
    csv.open(o.csv);
    if (!csv) throw std::runtime_error(o.csv + ": cannot write");
    bool first = true;
    balancer::dds::for_each_field(T{}, [&](const char* name, const auto&) {
      csv << (first ? "" : ",") << name;
      first = false;
    });
    csv << '\n';
  }
  long received = 0;
  std::uint64_t first_seq = 0, last_seq = 0, out_of_order = 0;
  const auto start = std::chrono::steady_clock::now();
  auto first_at = start, last_at = start;
  T samples[64];
  bool stopping = false;  // a signal or the duration: take what the reader holds, then end
  while (o.count == 0 || received < o.count) {
    stopping = stopping || g_stop ||
               (o.duration_s > 0 && std::chrono::steady_clock::now() - start >
                                        std::chrono::duration<double>(o.duration_s));
    const std::size_t n = reader->take(std::span<T>(samples, 64));
    if (n == 0 && stopping) break;
    if (n == 0) {
      // A reliable reader does not match a best-effort writer (balancerd on the wall clock
      // publishes its state so): record what it offers instead, and count what it loses.
      if (!best_effort && received == 0 && reader->offered_less()) {
        std::cerr << "balancer-echo: " << topic
                  << ": the writer offers best effort; recording best effort (samples lost on "
                     "the way are counted from their sequence numbers)\n";
        reader.emplace(p, type, topic, balancer::dds::kStateQos);  // only state is best effort
        best_effort = true;
      }
      std::this_thread::sleep_for(1ms);
      continue;
    }
    for (std::size_t i = 0; i < n && (o.count == 0 || received < o.count); ++i) {
      const T& s = samples[i];
      const auto now = std::chrono::steady_clock::now();
      if (received == 0) {
        first_seq = s.sequence_number;
        first_at = now;
      } else if (s.sequence_number <= last_seq) {
        ++out_of_order;
      }
      last_seq = std::max(last_seq, static_cast<std::uint64_t>(s.sequence_number));
      last_at = now;
      ++received;
      if (!o.quiet) {
        balancer::dds::for_each_field(s, [&](const char* name, const auto& v) {
          std::cout << name << ": ";
          put(std::cout, v);
          std::cout << '\n';
        });
        std::cout << "---\n";
      }
      if (csv.is_open()) {
        bool first = true;
        balancer::dds::for_each_field(s, [&](const char*, const auto& v) {
          csv << (first ? "" : ",");
          put(csv, v);
          first = false;
        });
        csv << '\n';
      }
    }
  }
  if (o.stats) {
    const double span = std::chrono::duration<double>(last_at - first_at).count();
    const std::uint64_t expected = received ? last_seq - first_seq + 1 : 0;
    const std::uint64_t lost =
        expected > static_cast<std::uint64_t>(received) ? expected - received : 0;
    std::cerr << "balancer-echo: " << topic << ": received " << received << ", rate "
              << (span > 0 ? (received - 1) / span : 0.0) << " Hz, lost " << lost << " of "
              << expected << " (from sequence numbers), out of order " << out_of_order << '\n';
    std::cout.flush();
    std::cout << "{\"received\": " << received << ", \"expected\": " << expected
              << ", \"lost\": " << lost << ", \"first_sequence\": " << first_seq
              << ", \"last_sequence\": " << last_seq
              << ", \"rate_hz\": " << (span > 0 ? (received - 1) / span : 0.0) << "}\n";
  }
  return 0;
}

// --mcap: the three topics, their bytes as on the wire, until the count, the duration or a
// signal; a chunk goes to disk every second, the summary at the end.
int record_mcap(const Options& o, const balancer::dds::Participant& p) {
  balancer::dds::McapRecorder rec(p, o.mcap, "balancer-echo");
  const std::size_t counted = o.topic == "state" ? 0 : o.topic == "diagnostics" ? 1 : 2;
  const auto start = std::chrono::steady_clock::now();
  auto flushed = start;
  for (;;) {
    const auto now = std::chrono::steady_clock::now();
    const bool stopping =
        g_stop || (o.duration_s > 0 && now - start > std::chrono::duration<double>(o.duration_s));
    const std::size_t n = rec.poll();
    if (o.count > 0 && rec.topics()[counted].written >= static_cast<std::uint64_t>(o.count)) break;
    if ((stopping && n == 0) || !rec.error().empty()) break;
    if (now - flushed > 1s) {
      rec.flush();
      flushed = now;
    }
    if (n == 0) std::this_thread::sleep_for(1ms);
  }
  rec.finish();
  std::cout.flush();
  std::cout << "{";
  for (const auto& t : rec.topics()) {
    if (t.best_effort) std::cerr << "balancer-echo: " << t.name << ": recorded best effort\n";
    if (o.stats) {
      std::cerr << "balancer-echo: " << t.name << ": wrote " << t.written << ", lost " << t.lost
                << " (from sequence numbers), out of order " << t.out_of_order << '\n';
    }
    std::cout << (&t == &rec.topics()[0] ? "" : ", ") << '"' << t.name
              << "\": {\"written\": " << t.written << ", \"unwritten\": " << t.unwritten
              << ", \"lost\": " << t.lost << ", \"out_of_order\": " << t.out_of_order
              << ", \"first_sequence\": " << t.first_sequence
              << ", \"last_sequence\": " << t.last_sequence << "}";
  }
  std::cout << "}\n";
  if (!rec.error().empty()) {
    std::cerr << "balancer-echo: " << rec.error() << " (the file is cut short there)\n";
    return 1;
  }
  std::cerr << "balancer-echo: wrote " << rec.path() << '\n';
  return 0;
}

int send(const Options& o, const balancer::dds::Participant& p) {
  balancer_msg_dds__Command_ c{};
  c.sequence_number =
      static_cast<std::uint64_t>(std::chrono::system_clock::now().time_since_epoch().count());
  if (o.send == "arm") {
    c.command = 0;
  } else if (o.send == "disarm") {
    c.command = 1;
  } else if (o.send == "estop") {
    c.command = 2;
  } else if (o.send == "identify-gap") {
    c.command = 4;
  } else if (o.send.rfind("controller=", 0) == 0 && o.send.size() > 11 &&
             o.send.size() - 11 < sizeof c.controller) {
    c.command = 3;
    std::strncpy(c.controller, o.send.c_str() + 11, sizeof c.controller - 1);
  } else {
    throw std::invalid_argument("--send '" + o.send +
                                "': expected arm, disarm, estop, identify-gap or controller=NAME");
  }
  balancer::dds::Writer<balancer_msg_dds__Command_> w(p, &balancer_msg_dds__Command__desc,
                                                      balancer::dds::kCommandTopic,
                                                      balancer::dds::kCommandQos);
  const auto timeout = std::chrono::milliseconds(std::llround(o.timeout_s * 1000.0));
  if (!w.wait_for_match(timeout)) {
    std::cerr << "balancer-echo: no subscriber on " << balancer::dds::kCommandTopic
              << " (is balancerd running with commands enabled, on this domain?)\n";
    return 3;
  }
  if (!w.write(c)) throw std::runtime_error("the command could not be written");
  if (!w.wait_for_acks(timeout)) {  // reliable: balancerd has it once it acknowledged
    std::cerr << "balancer-echo: " << o.send << " was not acknowledged within " << o.timeout_s
              << " s\n";
    return 4;
  }
  std::cerr << "balancer-echo: sent " << o.send << " (acknowledged)\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "balancer-echo: print, record and count balancerd's telemetry (DDS), or send a command"};
  Options o;
  app.add_option("topic", o.topic, "state, diagnostics or events")
      ->check(CLI::IsMember({"state", "diagnostics", "events"}));
  app.add_option("--count", o.count, "stop after N samples")->check(CLI::PositiveNumber);
  app.add_option("--duration", o.duration_s, "stop after S seconds")->check(CLI::PositiveNumber);
  auto* csv =
      app.add_option("--csv", o.csv, "record the samples to FILE (a header, one column per field)");
  app.add_flag("--stats", o.stats,
               "at the end, the received rate and the samples lost (sequence numbers)");
  app.add_flag("--quiet", o.quiet, "do not print the samples");
  app.add_option("--domain", o.domain, "DDS domain id")->check(CLI::Range(0, 232));
  app.add_option("--cyclone-config", o.cyclone_config,
                 "Cyclone DDS configuration file (default: CYCLONEDDS_URI)");
  app.add_option(
      "--enclave", o.enclave,
      "DDS Security: this program's identity, an enclave folder of scripts/make-keystore "
      "(an operator's to send commands; default: no security)");
  app.add_option("--send", o.send,
                 "send a command: arm, disarm, estop, identify-gap, controller=NAME");
  app.add_option("--timeout", o.timeout_s,
                 "with --send: seconds to wait for balancerd's subscription, then for its "
                 "acknowledgement")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--mcap", o.mcap,
                 "record state, diagnostics and events to FILE as MCAP (ROS 2 schemas, CDR as on "
                 "the wire: Foxglove, PlotJuggler); --count then counts the named topic")
      ->excludes(csv)
      ->excludes("--send");
  CLI11_PARSE(app, argc, argv);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    if (!o.cyclone_config.empty()) balancer::dds::use_config_file(o.cyclone_config);
    const balancer::dds::Participant p =
        o.enclave.empty() ? balancer::dds::Participant(o.domain)
                          : balancer::dds::Participant(
                                o.domain, balancer::dds::Security::from_enclave(o.enclave));
    if (!o.send.empty()) return send(o, p);
    if (!o.mcap.empty()) return record_mcap(o, p);
    namespace d = balancer::dds;
    if (o.topic == "state")
      return echo<balancer_msg_dds__State_>(o, p, &balancer_msg_dds__State__desc, d::kStateTopic,
                                            d::kStateRecorderQos);
    if (o.topic == "diagnostics") {
      return echo<balancer_msg_dds__Diagnostics_>(o, p, &balancer_msg_dds__Diagnostics__desc,
                                                  d::kDiagnosticsTopic, d::kDiagnosticsQos);
    }
    return echo<balancer_msg_dds__Event_>(o, p, &balancer_msg_dds__Event__desc, d::kEventsTopic,
                                          d::kEventsQos);
  } catch (const std::exception& e) {
    std::cerr << "balancer-echo: " << e.what() << '\n';
    return 2;
  }
}
