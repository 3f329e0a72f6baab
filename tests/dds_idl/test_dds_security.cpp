// DDS Security as a fleet deploys it: a keystore made by scripts/make-keystore (openssl), this
// test process holding balancerd's identity (Cyclone gives a process one identity), and
// balancer-echo run as the operator, the observer, an unsecured program and two forgers. What
// arrives is read by the test's own reader; nothing here trusts balancer-echo's word for it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>
#include <vector>

#include "balancer/dds/dds.hpp"
#include "support/child_process.hpp"

namespace {

using namespace std::chrono_literals;
namespace dds = balancer::dds;

using balancer::test::read_file;
using balancer::test::still_running;
using balancer::test::wait_exit;

// A keystore of the fleet (balancerd, operator, observer) and one of an attacker who made a CA
// of their own with the same names, in a folder of this test process.
class Keystores {
 public:
  Keystores()
      : dir_(std::string(BALANCER_BINARY_DIR) + "/security-test-" + std::to_string(getpid())) {
    std::filesystem::remove_all(dir_);
    const std::string make = std::string(BALANCER_SOURCE_DIR) + "/scripts/make-keystore ";
    ok_ = std::system((make + dir_ + "/fleet >/dev/null").c_str()) == 0 &&
          std::system((make + dir_ + "/rogue >/dev/null").c_str()) == 0;
  }
  ~Keystores() { std::filesystem::remove_all(dir_); }
  [[nodiscard]] bool ok() const { return ok_; }
  [[nodiscard]] std::string enclave(const std::string& store, const std::string& who) const {
    return dir_ + "/" + store + "/enclaves/" + who;
  }
  [[nodiscard]] const std::string& dir() const { return dir_; }

  // The fleet's observer certificate with permissions that grant it the operator's commands,
  // signed by the attacker's permissions CA (which the forger then names as its own, with the
  // governance it signed too): valid in the forger's own eyes.
  std::string forged_observer() const {
    const std::string e = dir_ + "/forged";
    std::filesystem::copy(enclave("fleet", "observer"), e);
    std::string grant = read_file(enclave("fleet", "operator") + "/permissions.xml");
    const std::string from = "CN=operator,O=Balancer", to = "CN=observer,O=Balancer";
    grant.replace(grant.find(from), from.size(), to);
    std::ofstream(e + "/permissions.xml") << grant;
    for (const char* f : {"public/permissions_ca.cert.pem", "governance.p7s"}) {
      std::filesystem::copy_file(dir_ + "/rogue/" + f,
                                 e + "/" + std::filesystem::path(f).filename().string(),
                                 std::filesystem::copy_options::overwrite_existing);
    }
    const std::string sign = "openssl smime -sign -text -in " + e + "/permissions.xml -out " + e +
                             "/permissions.p7s -signer " + e + "/permissions_ca.cert.pem -inkey " +
                             dir_ + "/rogue/private/permissions_ca.key.pem";
    EXPECT_EQ(std::system(sign.c_str()), 0);
    return e;
  }

 private:
  std::string dir_;
  bool ok_ = false;
};

// balancer-echo with these arguments, its stdout and stderr to OUT.out and OUT.err.
pid_t echo(std::vector<std::string> args, int domain, const std::string& out) {
  args.insert(args.begin(), BALANCER_ECHO_EXE);
  for (const std::string& a :
       {std::string("--domain"), std::to_string(domain), std::string("--cyclone-config"),
        std::string(dds::kLoopbackConfig)}) {
    args.push_back(a);
  }
  return balancer::test::spawn(args, out + ".out", out + ".err");
}

std::size_t take_all(dds::Reader<balancer_msg_dds__Command_>& r,
                     std::vector<balancer_msg_dds__Command_>& into) {
  balancer_msg_dds__Command_ got[8];
  const std::size_t n = r.take(std::span(got));
  into.insert(into.end(), got, got + n);
  return n;
}

// balancerd's side, in this process: the fleet's balancerd identity and a command reader.
struct Balancerd {
  Balancerd(const Keystores& keys, int domain)
      : participant(domain, identity(keys)),
        commands(participant, &balancer_msg_dds__Command__desc, dds::kCommandTopic,
                 dds::kCommandQos) {}
  static dds::Security identity(const Keystores& keys) {
    dds::use_config_file(dds::kLoopbackConfig);
    return dds::Security::from_enclave(keys.enclave("fleet", "balancerd"));
  }
  dds::Participant participant;
  dds::Reader<balancer_msg_dds__Command_> commands;
};

// Only the operator's command reaches balancerd's reader. The unsecured program and the two
// forgers (the operator's name under another CA; the observer with permissions it signed itself)
// start first and keep trying for a minute; the observer is refused its writer at once.
TEST(DdsSecurity, OnlyTheOperatorsCommandReachesBalancerd) {
  Keystores keys;
  ASSERT_TRUE(keys.ok()) << "scripts/make-keystore failed";
  const int domain = 100 + (getpid() + 37) % 100;
  Balancerd balancerd(keys, domain);
  const std::string out = keys.dir() + "/echo";
  const std::vector<std::string> arm = {"--send", "arm", "--timeout", "600"};
  const auto with = [](std::vector<std::string> a, const std::string& enclave) {
    a.push_back("--enclave");
    a.push_back(enclave);
    return a;
  };
  const pid_t plain = echo(arm, domain, out + "-plain");
  const pid_t impostor = echo(with(arm, keys.enclave("rogue", "operator")), domain, out + "-imp");
  const pid_t forger = echo(with(arm, keys.forged_observer()), domain, out + "-forged");

  EXPECT_NE(wait_exit(echo(with(arm, keys.enclave("fleet", "observer")), domain, out + "-obs")), 0);
  EXPECT_NE(read_file(out + "-obs.err").find("Not Allowed By Security"), std::string::npos)
      << read_file(out + "-obs.err");

  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(wait_exit(echo({"--send", "estop", "--timeout", "60", "--enclave",
                            keys.enclave("fleet", "operator")},
                           domain, out + "-op")),
            0)
      << read_file(out + "-op.err");
  const auto operator_took = std::chrono::steady_clock::now() - start;
  std::cout << "the operator's command was matched, sent and acknowledged in "
            << std::chrono::duration_cast<std::chrono::milliseconds>(operator_took).count()
            << " ms (a figure, not asserted)\n";
  std::vector<balancer_msg_dds__Command_> got;
  for (int i = 0; i < 500 && got.empty(); ++i) {
    take_all(balancerd.commands, got);
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].command, 2) << "the operator's e-stop";

  // The others had longer than the operator needed from start to acknowledgement (and twice
  // that again): a program that may write commands would have been matched by now.
  std::this_thread::sleep_for(std::max<std::chrono::steady_clock::duration>(2 * operator_took, 3s));
  take_all(balancerd.commands, got);
  EXPECT_EQ(got.size(), 1u) << "nothing but the operator's command arrived";
  for (const auto& [pid, name] :
       {std::pair{plain, "-plain"}, std::pair{impostor, "-imp"}, std::pair{forger, "-forged"}}) {
    EXPECT_TRUE(still_running(pid))
        << name
        << " is still waiting for balancerd's subscription: " << read_file(out + name + ".err");
    kill(pid, SIGKILL);
    wait_exit(pid);
  }
}

// A lost operator laptop: the fleet revokes that identity (make-keystore --revoke) and adds a new
// one; balancerd's enclave gets the new revocation list. The old identity, with every one of its
// files unchanged, is no longer heard; the new one is.
TEST(DdsSecurity, ARevokedOperatorIsNotHeard) {
  Keystores keys;
  ASSERT_TRUE(keys.ok()) << "scripts/make-keystore failed";
  const std::string fleet = keys.dir() + "/fleet";
  const std::string lost = keys.dir() + "/lost-operator";
  std::filesystem::copy(keys.enclave("fleet", "operator"), lost);
  ASSERT_EQ(std::system((std::string(BALANCER_SOURCE_DIR) + "/scripts/make-keystore " + fleet +
                         " --revoke operator alice:operator >/dev/null")
                            .c_str()),
            0);
  ASSERT_TRUE(std::filesystem::exists(keys.enclave("fleet", "balancerd") + "/crl.pem"));
  const int domain = 100 + (getpid() + 83) % 100;
  Balancerd balancerd(keys, domain);
  const std::string out = keys.dir() + "/echo";
  const pid_t old =
      echo({"--send", "arm", "--timeout", "600", "--enclave", lost}, domain, out + "-lost");
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(wait_exit(echo(
                {"--send", "estop", "--timeout", "60", "--enclave", keys.enclave("fleet", "alice")},
                domain, out + "-alice")),
            0)
      << read_file(out + "-alice.err");
  const auto alice_took = std::chrono::steady_clock::now() - start;
  std::this_thread::sleep_for(std::max<std::chrono::steady_clock::duration>(2 * alice_took, 3s));
  std::vector<balancer_msg_dds__Command_> got;
  take_all(balancerd.commands, got);
  ASSERT_EQ(got.size(), 1u) << "alice's e-stop and nothing else";
  EXPECT_EQ(got[0].command, 2);
  EXPECT_TRUE(still_running(old)) << "the revoked operator is still waiting: "
                                  << read_file(out + "-lost.err");
  kill(old, SIGKILL);
  wait_exit(old);
}

// The telemetry is the fleet's too: an observer records it, an unsecured program sees nothing.
TEST(DdsSecurity, OnlyTheFleetSeesTheTelemetry) {
  Keystores keys;
  ASSERT_TRUE(keys.ok()) << "scripts/make-keystore failed";
  const int domain = 100 + (getpid() + 61) % 100;
  dds::use_config_file(dds::kLoopbackConfig);
  const dds::Participant p(domain, dds::Security::from_enclave(keys.enclave("fleet", "balancerd")));
  dds::Writer<balancer_msg_dds__State_> w(p, &balancer_msg_dds__State__desc, dds::kStateTopic,
                                          dds::kStateLosslessQos);
  const std::string out = keys.dir() + "/echo";
  const std::vector<std::string> record = {"state", "--quiet", "--stats"};
  const pid_t plain = echo(record, domain, out + "-plain");
  std::vector<std::string> observe = record;
  for (const std::string& a : {std::string("--count"), std::string("200"), std::string("--enclave"),
                               keys.enclave("fleet", "observer")}) {
    observe.push_back(a);
  }
  const pid_t observer = echo(observe, domain, out + "-obs");
  ASSERT_TRUE(w.wait_for_match(60s)) << "the observer never subscribed";
  for (std::uint64_t seq = 0; seq < 200; ++seq) {
    balancer_msg_dds__State_ s{};
    s.sequence_number = seq;
    ASSERT_TRUE(w.write(s));
  }
  ASSERT_TRUE(w.wait_for_acks(60s)) << "a reliable reader acknowledged every sample";
  EXPECT_EQ(wait_exit(observer), 0) << "it ends after its 200th sample";
  kill(plain, SIGTERM);  // it prints its count on a signal
  EXPECT_EQ(wait_exit(plain), 0);
  const auto seen = nlohmann::json::parse(read_file(out + "-obs.out"));
  EXPECT_EQ(seen["received"], 200) << seen.dump();
  const auto unseen = nlohmann::json::parse(read_file(out + "-plain.out"));
  EXPECT_EQ(unseen["received"], 0) << unseen.dump();
}

TEST(DdsSecurity, AnIncompleteEnclaveIsNamed) {
  Keystores keys;
  ASSERT_TRUE(keys.ok()) << "scripts/make-keystore failed";
  const std::string e = keys.enclave("fleet", "operator");
  std::filesystem::remove(e + "/permissions.p7s");
  try {
    (void)dds::Security::from_enclave(e);
    FAIL() << "an enclave without permissions.p7s was taken";
  } catch (const std::runtime_error& err) {
    EXPECT_NE(std::string(err.what()).find(e + " has no permissions.p7s"), std::string::npos)
        << err.what();
  }
  EXPECT_THROW((void)dds::Security::from_enclave(keys.dir() + "/none"), std::runtime_error);
  const std::string out = keys.dir() + "/echo-bad";
  EXPECT_NE(wait_exit(echo({"--send", "arm", "--enclave", e}, 100 + getpid() % 100, out)), 0);
  EXPECT_NE(read_file(out + ".err").find("has no permissions.p7s"), std::string::npos)
      << read_file(out + ".err");
}

}  // namespace
