// A second process for the DDS tests (real inter-process traffic over loopback UDP):
//   dds_test_peer tf-reader DOMAIN NS              reliable rt/NS/tf reader (like tf2_ros);
//                                                  prints "matched" once a writer matched,
//                                                  then idles until killed (the test SIGSTOPs it)
//   dds_test_peer echo TOPIC DOMAIN NS COUNT TIMEOUT   run_echo (agriloc echo's engine)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "agriloc/dds/echo.hpp"
#include "dds_test_util.hpp"

using namespace agriloc::dds;

int main(int argc, char** argv) {
  if (argc >= 4 && std::strcmp(argv[1], "tf-reader") == 0) {
    auto r = test::make_reader(std::atoll(argv[2]), argv[3], Topic::kTf, {true, false, 100});
    if (r.reader <= 0) return 1;
    if (!test::wait_until([&] { return test::reader_matches(r.reader) >= 1; }, 10.0)) return 1;
    std::printf("matched\n");
    std::fflush(stdout);
    for (;;) std::this_thread::sleep_for(std::chrono::seconds(1));  // never takes a sample
  }
  if (argc >= 7 && std::strcmp(argv[1], "echo") == 0) {
    EchoOptions o;
    const auto topic = echo_topic_from_name(argv[2]);
    if (!topic) return 2;
    o.topic = *topic;
    o.domain_id = std::atoll(argv[3]);
    o.ros_namespace = argv[4];
    o.count = std::atoll(argv[5]);
    o.timeout_s = std::atof(argv[6]);
    auto n = run_echo(o, stdout, stderr);
    return n && *n >= o.count ? 0 : 1;
  }
  std::fprintf(stderr, "usage: dds_test_peer tf-reader DOMAIN NS | echo TOPIC DOMAIN NS COUNT TIMEOUT\n");
  return 2;
}
