#include "balancer/dds/dds.hpp"

#include <dds/ddsi/ddsi_serdata.h>

#include <array>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <thread>

namespace balancer::dds {
namespace {

[[noreturn]] void fail(const std::string& what, dds_return_t rc) {
  throw std::runtime_error("DDS: " + what + ": " + dds_strretcode(rc));
}

}  // namespace

void use_config_file(const std::string& path) {
  if (!std::filesystem::exists(path))
    throw std::runtime_error("DDS: no Cyclone configuration at " + path);
  ::setenv("CYCLONEDDS_URI", ("file://" + std::filesystem::absolute(path).string()).c_str(), 1);
}

Security Security::from_enclave(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code no_throw;
  if (!fs::is_directory(dir, no_throw))
    throw std::runtime_error("DDS Security: no enclave folder at " + dir);
  const fs::path base = fs::absolute(dir);
  const auto file = [&](const char* name) {
    const fs::path f = base / name;
    if (!fs::is_regular_file(f, no_throw))
      throw std::runtime_error("DDS Security: the enclave " + dir + " has no " + name);
    return "file:" + f.string();
  };
  Security s;
  s.enclave = dir;
  s.identity_ca = file("identity_ca.cert.pem");
  s.certificate = file("cert.pem");
  s.private_key = file("key.pem");
  s.permissions_ca = file("permissions_ca.cert.pem");
  s.governance = file("governance.p7s");
  s.permissions = file("permissions.p7s");
  if (fs::exists(base / "crl.pem", no_throw)) s.revoked = file("crl.pem");
  return s;
}

Participant::Participant(int domain_id, const std::optional<Security>& security) {
  dds_qos_t* qos = nullptr;
  if (security) {
    // As participant properties (Cyclone's dds.sec.* names). Given so, Cyclone wants the plugins
    // named too: their default names, which Debian's libddsc finds in its own folder.
    qos = dds_create_qos();
    for (const auto& [plugin, library, what] :
         {std::array<const char*, 3>{"auth", "dds_security_auth", "authentication"},
          std::array<const char*, 3>{"access", "dds_security_ac", "access_control"},
          std::array<const char*, 3>{"crypto", "dds_security_crypto", "crypto"}}) {
      const std::string key = std::string("dds.sec.") + plugin + ".library.";
      dds_qset_prop(qos, (key + "path").c_str(), library);
      dds_qset_prop(qos, (key + "init").c_str(), (std::string("init_") + what).c_str());
      dds_qset_prop(qos, (key + "finalize").c_str(), (std::string("finalize_") + what).c_str());
    }
    dds_qset_prop(qos, "dds.sec.auth.identity_ca", security->identity_ca.c_str());
    dds_qset_prop(qos, "dds.sec.auth.identity_certificate", security->certificate.c_str());
    dds_qset_prop(qos, "dds.sec.auth.private_key", security->private_key.c_str());
    dds_qset_prop(qos, "dds.sec.access.permissions_ca", security->permissions_ca.c_str());
    dds_qset_prop(qos, "dds.sec.access.governance", security->governance.c_str());
    dds_qset_prop(qos, "dds.sec.access.permissions", security->permissions.c_str());
    if (!security->revoked.empty())  // Cyclone's own name: the OMG specification has none
      dds_qset_prop(qos, "org.eclipse.cyclonedds.sec.auth.crl", security->revoked.c_str());
  }
  handle_ = dds_create_participant(static_cast<dds_domainid_t>(domain_id), qos, nullptr);
  if (qos != nullptr) dds_delete_qos(qos);
  if (handle_ < 0) {
    fail("participant on domain " + std::to_string(domain_id) +
             (security ? " with the identity in " + security->enclave +
                             " (Cyclone's reason is printed above)"
                       : std::string(" (check CYCLONEDDS_URI)")),
         handle_);
  }
}

Participant::~Participant() {
  dds_delete(handle_);
}

Endpoint::Endpoint(const Participant& p, const dds_topic_descriptor_t* type, const char* topic,
                   const Qos& q, bool writer)
    : writer_(writer) {
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, q.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(q.max_blocking_ms));
  dds_qset_durability(qos,
                      q.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  const dds_history_kind_t kind = q.depth > 0 ? DDS_HISTORY_KEEP_LAST : DDS_HISTORY_KEEP_ALL;
  const int32_t depth = q.depth > 0 ? q.depth : DDS_LENGTH_UNLIMITED;
  dds_qset_history(qos, kind, depth);
  // What a transient-local writer keeps for readers that come later is its durability service's
  // history, 1 sample unless set (measured: a late reader of 30 events got the last one only).
  if (q.transient_local) {
    dds_qset_durability_service(qos, 0, kind, depth, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED);
  }
  // The topic with Cyclone's default QoS: the endpoint's own QoS is what counts, and one
  // participant may then have endpoints of different QoS on one topic (balancerd's recorder
  // reads the state it publishes) without "inconsistent policy".
  topic_ = dds_create_topic(p.handle(), type, topic, nullptr, nullptr);
  if (topic_ < 0) {
    dds_delete_qos(qos);
    fail(std::string("topic ") + topic, topic_);
  }
  handle_ = writer ? dds_create_writer(p.handle(), topic_, qos, nullptr)
                   : dds_create_reader(p.handle(), topic_, qos, nullptr);
  dds_delete_qos(qos);
  if (handle_ < 0) fail(std::string(writer ? "writer on " : "reader on ") + topic, handle_);
}

Endpoint::~Endpoint() {
  dds_delete(handle_);
  dds_delete(topic_);
}

bool Endpoint::offered_less() const noexcept {
  dds_requested_incompatible_qos_status_t s;
  return !writer_ && dds_get_requested_incompatible_qos_status(handle_, &s) == DDS_RETCODE_OK &&
         s.total_count > 0;
}

bool Endpoint::wait_for_match(std::chrono::milliseconds timeout) const {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (writer_) {
      dds_publication_matched_status_t s;
      if (dds_get_publication_matched_status(handle_, &s) == DDS_RETCODE_OK && s.current_count > 0)
        return true;
    } else {
      dds_subscription_matched_status_t s;
      if (dds_get_subscription_matched_status(handle_, &s) == DDS_RETCODE_OK && s.current_count > 0)
        return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

std::size_t CdrReader::take(std::vector<CdrSample>& out) {
  constexpr std::uint32_t kMax = 64;
  std::array<ddsi_serdata*, kMax> data{};
  std::array<dds_sample_info_t, kMax> infos{};
  const dds_return_t got = dds_takecdr(e_.handle(), data.data(), kMax, infos.data(), DDS_ANY_STATE);
  if (got < 0) fail("taking serialized samples", got);
  // Every taken reference released, also when a copy below throws (bad_alloc).
  struct Release {
    std::array<ddsi_serdata*, kMax>& d;
    dds_return_t n;
    ~Release() {
      for (dds_return_t i = 0; i < n; ++i) ddsi_serdata_unref(d[static_cast<std::size_t>(i)]);
    }
  } release{data, got};
  std::size_t valid = 0;
  for (dds_return_t i = 0; i < got; ++i) {
    ddsi_serdata* d = data[static_cast<std::size_t>(i)];
    const dds_sample_info_t& info = infos[static_cast<std::size_t>(i)];
    if (!info.valid_data) continue;
    CdrSample s;
    s.bytes.resize(ddsi_serdata_size(d));  // the encapsulation header included
    ddsi_serdata_to_ser(d, 0, s.bytes.size(), s.bytes.data());
    s.source_time_ns = info.source_timestamp;
    out.push_back(std::move(s));
    ++valid;
  }
  return valid;
}

}  // namespace balancer::dds
