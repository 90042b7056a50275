<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>agriloc</name>
  <version>0.1.0</version>
  <description>
    AMCL+NDT localisation daemon for agricultural robots (Husky + Hokuyo UTM-30LX): SCIP 2.0 laser
    driver, SocketCAN wheel odometry, a bounded-time estimator and ROS 2 topics over Cyclone DDS.
    Exports the CMake package agriloc (agriloc::estimator, agriloc::drivers).
  </description>
  <maintainer email="agriloc@example.org">agriloc maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>cmake</buildtool_depend>
  <buildtool_depend>pkg-config</buildtool_depend>

  <depend>eigen</depend>
  <depend>yaml-cpp</depend>
  <depend>tl-expected</depend>
  <depend>cyclonedds</depend>
  <depend>libusb-1.0-dev</depend>
  <depend>libsystemd-dev</depend>
  <depend>liblz4-dev</depend>
  <depend>libzstd-dev</depend>
  <depend>sqlite3</depend>

  <test_depend>gtest</test_depend>
  <test_depend>benchmark</test_depend>

  <export>
    <build_type>cmake</build_type>
  </export>
</package>
