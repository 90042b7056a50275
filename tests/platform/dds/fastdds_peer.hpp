#pragma once
// A ROS-2-style peer on eProsima Fast DDS 2.9 (Debian libfastrtps-dev), the DDS of ROS 2's
// default RMW: a second, independent DDS implementation to test agriloc's wire behaviour
// against. Loopback only: the builtin transports are replaced by one UDPv4 transport whitelisted
// to 127.0.0.1, no multicast locators, discovery by the unicast initial peer 127.0.0.1.
//
// The topic type is hand-written (fastddsgen, a Java tool, is not needed): RawType carries the
// serialized payload as bytes under any type name, and the tests encode and decode the fields
// with Fast CDR (eprosima::fastcdr, the CDR library Fast DDS uses), so no agriloc code is
// involved on this side of the wire.

#include <chrono>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

namespace agriloc::fastdds_peer {

namespace fdds = eprosima::fastdds::dds;

/// One sample: its serialized payload including the 4-byte encapsulation header.
struct RawSample {
  std::vector<std::uint8_t> bytes;
};

class RawType : public fdds::TopicDataType {
 public:
  explicit RawType(const std::string& type_name) {
    setName(type_name.c_str());
    // Payload buffer: agriloc's samples are a few KiB; a map (OccupancyGrid) takes megabytes.
    m_typeSize = type_name.find("OccupancyGrid") != std::string::npos ? 8 * 1024 * 1024 : 256 * 1024;
    m_isGetKeyDefined = false;
  }
  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override {
    const auto& s = *static_cast<RawSample*>(data);
    if (s.bytes.size() > payload->max_size) return false;
    std::memcpy(payload->data, s.bytes.data(), s.bytes.size());
    payload->length = static_cast<std::uint32_t>(s.bytes.size());
    payload->encapsulation = CDR_LE;
    return true;
  }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    auto& s = *static_cast<RawSample*>(data);
    s.bytes.assign(payload->data, payload->data + payload->length);
    return true;
  }
  std::function<std::uint32_t()> getSerializedSizeProvider(void* data) override {
    return [data] { return static_cast<std::uint32_t>(static_cast<RawSample*>(data)->bytes.size()); };
  }
  void* createData() override { return new RawSample(); }
  void deleteData(void* data) override { delete static_cast<RawSample*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

/// A CDR decoder over one sample (XCDR1, little endian, alignment from after the header).
class Decoder {
 public:
  explicit Decoder(RawSample& s)
      : buf_(reinterpret_cast<char*>(s.bytes.data()), s.bytes.size()),
        cdr_(buf_, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR) {
    cdr_.read_encapsulation();
  }
  template <class T>
  T get() {
    T v{};
    cdr_ >> v;
    return v;
  }
  std::string str() {
    std::string v;
    cdr_ >> v;
    return v;
  }
  /// Header: stamp (sec, nanosec) and frame id.
  struct Header {
    std::int32_t sec{0};
    std::uint32_t nanosec{0};
    std::string frame_id;
  };
  Header header() {
    Header h;
    h.sec = get<std::int32_t>();
    h.nanosec = get<std::uint32_t>();
    h.frame_id = str();
    return h;
  }

 private:
  eprosima::fastcdr::FastBuffer buf_;
  eprosima::fastcdr::Cdr cdr_;
};

/// A CDR encoder producing one sample's bytes (with the CDR_LE header).
class Encoder {
 public:
  explicit Encoder(std::size_t capacity = 64 * 1024)
      : bytes_(capacity), buf_(reinterpret_cast<char*>(bytes_.data()), bytes_.size()),
              cdr_(buf_, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR) {
    cdr_.serialize_encapsulation();
  }
  template <class T>
  Encoder& put(const T& v) {
    cdr_ << v;
    return *this;
  }
  RawSample sample() {
    RawSample s;
    s.bytes.assign(bytes_.begin(), bytes_.begin() + static_cast<std::ptrdiff_t>(cdr_.getSerializedDataLength()));
    return s;
  }

 private:
  std::vector<std::uint8_t> bytes_;
  eprosima::fastcdr::FastBuffer buf_;
  eprosima::fastcdr::Cdr cdr_;
};

struct Qos {
  bool reliable{true};
  bool transient_local{false};
  std::int32_t depth{10};
};

class Peer {
 public:
  explicit Peer(std::uint32_t domain) {
    fdds::DomainParticipantQos pq;
    pq.name("agriloc_fastdds_peer");
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    udp->maxInitialPeersRange = 32;  // Cyclone's participant index may be well above 0
    pq.transport().use_builtin_transports = false;
    pq.transport().user_transports.push_back(udp);
    auto& b = pq.wire_protocol().builtin;
    b.avoid_builtin_multicast = true;
    b.metatrafficMulticastLocatorList.clear();
    eprosima::fastrtps::rtps::Locator_t peer;
    eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, "127.0.0.1");
    b.initialPeersList.push_back(peer);
    // "enclave=/;" as a ROS 2 context: a ROS graph would list this participant.
    const std::string enclave = "enclave=/;";
    pq.user_data().data_vec(std::vector<eprosima::fastrtps::rtps::octet>(enclave.begin(), enclave.end()));
    participant_ = fdds::DomainParticipantFactory::get_instance()->create_participant(domain, pq);
    if (participant_ == nullptr) return;
    publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~Peer() {
    if (participant_ == nullptr) return;
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;
  [[nodiscard]] bool ok() const { return participant_ != nullptr && publisher_ != nullptr && subscriber_ != nullptr; }

  fdds::DataReader* reader(const std::string& topic, const std::string& type, const Qos& q) {
    fdds::Topic* t = topic_for(topic, type);
    if (t == nullptr) return nullptr;
    fdds::DataReaderQos rq = subscriber_->get_default_datareader_qos();
    rq.reliability().kind = q.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    rq.durability().kind = q.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    rq.history().depth = q.depth;
    return subscriber_->create_datareader(t, rq);
  }
  fdds::DataWriter* writer(const std::string& topic, const std::string& type, const Qos& q) {
    fdds::Topic* t = topic_for(topic, type);
    if (t == nullptr) return nullptr;
    fdds::DataWriterQos wq = publisher_->get_default_datawriter_qos();
    wq.reliability().kind = q.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    wq.durability().kind = q.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    wq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    wq.history().depth = q.depth;
    return publisher_->create_datawriter(t, wq);
  }

 private:
  fdds::Topic* topic_for(const std::string& topic, const std::string& type) {
    if (participant_->find_type(type).empty()) {
      fdds::TypeSupport ts(new RawType(type));
      if (ts.register_type(participant_) != ReturnCode_t::RETCODE_OK) return nullptr;
    }
    return participant_->create_topic(topic, type, fdds::TOPIC_QOS_DEFAULT);
  }

  fdds::DomainParticipant* participant_{nullptr};
  fdds::Publisher* publisher_{nullptr};
  fdds::Subscriber* subscriber_{nullptr};
};

inline std::uint32_t matches(fdds::DataReader* r) {
  fdds::SubscriptionMatchedStatus s;
  r->get_subscription_matched_status(s);
  return static_cast<std::uint32_t>(s.current_count);
}
inline std::uint32_t matches(fdds::DataWriter* w) {
  fdds::PublicationMatchedStatus s;
  w->get_publication_matched_status(s);
  return static_cast<std::uint32_t>(s.current_count);
}

/// Take one valid sample, true if there was one.
inline bool take(fdds::DataReader* r, RawSample& out) {
  fdds::SampleInfo info;
  while (r->take_next_sample(&out, &info) == ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) return true;
  }
  return false;
}

}  // namespace agriloc::fastdds_peer
