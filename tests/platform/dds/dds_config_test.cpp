// config/cyclonedds-robot.xml is accepted by Cyclone 0.10.2, checked on loopback only: the
// interface is substituted with "lo" and multicast switched off before the domain is
// created, so nothing leaves this machine. cyclonedds-lo.xml itself is what CTest uses.
// Domains 22 and 23 (each dds_create_domain id may exist once per process).

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "dds/dds.h"

namespace {

std::string read(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

void replace(std::string& s, const std::string& from, const std::string& to) {
  const auto pos = s.find(from);
  ASSERT_NE(pos, std::string::npos) << from;
  s.replace(pos, from.size(), to);
}

std::string robot_config_on_loopback() {
  std::string xml = read(std::string(AGRILOC_SOURCE_DIR) + "/config/cyclonedds-robot.xml");
  EXPECT_FALSE(xml.empty());
  replace(xml, "<NetworkInterface name=\"eth0\"", "<NetworkInterface name=\"lo\"");
  replace(xml, "<AllowMulticast>spdp</AllowMulticast>", "<AllowMulticast>false</AllowMulticast>");
  return xml;
}

TEST(DdsConfig, RobotConfigurationIsValidForThisCyclone) {
  const std::string xml = robot_config_on_loopback();
  const dds_entity_t domain = dds_create_domain(22, xml.c_str());
  ASSERT_GT(domain, 0) << dds_strretcode(domain);
  const dds_entity_t pp = dds_create_participant(22, nullptr, nullptr);
  EXPECT_GT(pp, 0) << dds_strretcode(pp);
  dds_delete(domain);
}

TEST(DdsConfig, AMisspelledElementIsRejected) {  // the check above can fail
  std::string xml = robot_config_on_loopback();
  replace(xml, "<MaxMessageSize>", "<MaxMesageSize>");
  replace(xml, "</MaxMessageSize>", "</MaxMesageSize>");
  const dds_entity_t domain = dds_create_domain(23, xml.c_str());
  EXPECT_LT(domain, 0);
  if (domain > 0) dds_delete(domain);
}

}  // namespace
