#pragma once
// Helpers for the DDS tests: an rmw_cyclonedds-like reader (no type information, rmw's
// QoS mapping), waiting for matches and samples with bounded timeouts, unique namespaces.

#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>

#include "agriloc/dds/wire.hpp"

namespace agriloc::dds::test {

inline constexpr double kMatchTimeoutS = 5.0;

/// A namespace no concurrently running test (another build dir, another helper) shares.
inline std::string unique_ns(const std::string& test) {
  return "agriloc_test_" + test + "_" + std::to_string(static_cast<long>(getpid()));
}

/// A participant + topic + reader as rmw_cyclonedds would create them for a subscription.
struct RmwReader {
  Entity participant;
  dds_entity_t topic{0};
  dds_entity_t reader{0};
};

inline RmwReader make_reader(std::int64_t domain, const std::string& ns, Topic t, const QosProfile& qos,
                             const dds_topic_descriptor_t* desc = nullptr) {
  RmwReader r;
  auto pp = create_ros_participant(domain);
  if (!pp) return r;
  r.participant = std::move(*pp);
  const std::string name = dds_topic_name(*normalize_ros_namespace(ns), topic_spec(t).ros_name);
  r.topic = dds_create_topic(r.participant.get(), desc != nullptr ? desc : &ros_descriptor(t), name.c_str(),
                             nullptr, nullptr);
  Qos q;
  fill_ros_qos(q.get(), qos, DDS_INFINITY);
  r.reader = dds_create_reader(r.participant.get(), r.topic, q.get(), nullptr);
  return r;
}

template <class Pred>
bool wait_until(Pred&& pred, double timeout_s = kMatchTimeoutS) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return pred();
}

inline std::uint32_t reader_matches(dds_entity_t reader) {
  dds_subscription_matched_status_t s{};
  dds_get_subscription_matched_status(reader, &s);
  return s.current_count;
}
inline std::uint32_t writer_matches(dds_entity_t writer) {
  dds_publication_matched_status_t s{};
  dds_get_publication_matched_status(writer, &s);
  return s.current_count;
}

/// Take one valid sample (waiting up to timeout_s) and hand it to `f` as `const T&`.
template <class T, class F>
bool take_one(dds_entity_t reader, F&& f, double timeout_s = kMatchTimeoutS) {
  bool got = false;
  wait_until(
      [&] {
        void* samples[1] = {nullptr};
        dds_sample_info_t info{};
        const dds_return_t n = dds_take(reader, samples, &info, 1, 1);
        if (n <= 0) return false;
        if (info.valid_data) {
          f(*static_cast<const T*>(samples[0]));
          got = true;
        }
        dds_return_loan(reader, samples, n);
        return got;
      },
      timeout_s);
  return got;
}

}  // namespace agriloc::dds::test
