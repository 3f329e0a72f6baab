#include "balancer/dds/dds.hpp"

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

Participant::Participant(int domain_id) {
  handle_ = dds_create_participant(static_cast<dds_domainid_t>(domain_id), nullptr, nullptr);
  if (handle_ < 0)
    fail("participant on domain " + std::to_string(domain_id) + " (check CYCLONEDDS_URI)", handle_);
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
  if (q.depth > 0) {
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, q.depth);
  } else {
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, DDS_LENGTH_UNLIMITED);
  }
  topic_ = dds_create_topic(p.handle(), type, topic, qos, nullptr);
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

}  // namespace balancer::dds
