// MCAP reader on hand-built files: every chunk compression, CRCs, truncation,
// malformed records.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "agriloc/bag/mcap.hpp"
#include "bag_test_util.hpp"

namespace agriloc::bag {
namespace {

using mcap::McapReader;
using mcap::MessageView;
using test::Buf;

struct Read {
  std::string topic;
  std::string type;
  std::uint64_t log_time;
  Buf data;
};

std::vector<Read> read_all(const Buf& file) {
  McapReader r("test.mcap", mcap::Bytes(file.data(), file.size()));
  std::vector<Read> out;
  MessageView m;
  while (r.next(m)) {
    out.push_back({m.channel->topic, m.channel->schema_name, m.log_time_ns, Buf(m.data.begin(), m.data.end())});
  }
  return out;
}

BagError read_error(const Buf& file) {
  try {
    (void)read_all(file);
  } catch (const BagError& e) {
    return e;
  }
  ADD_FAILURE() << "no BagError";
  return BagError(BagErrc::kOpen, "none");
}

/// Schema, two channels, five messages, as rosbag2 puts them in a chunk.
Buf sample_records() {
  Buf r;
  auto add = [&](const Buf& b) { r.insert(r.end(), b.begin(), b.end()); };
  add(test::schema_rec(1, "sensor_msgs/msg/LaserScan", "std_msgs/Header header\n"));
  add(test::schema_rec(2, "nav_msgs/msg/Odometry"));
  add(test::channel_rec(1, 1, "/scan"));
  add(test::channel_rec(2, 2, "/odom"));
  for (std::uint32_t i = 0; i < 5; ++i) {
    add(test::message_rec(static_cast<std::uint16_t>(1 + i % 2), i, 1000 + i, Buf(3 + i, static_cast<std::uint8_t>(i))));
  }
  return r;
}

void expect_sample(const std::vector<Read>& got) {
  ASSERT_EQ(got.size(), 5u);
  for (std::uint32_t i = 0; i < 5; ++i) {
    EXPECT_EQ(got[i].topic, i % 2 == 0 ? "/scan" : "/odom");
    EXPECT_EQ(got[i].type, i % 2 == 0 ? "sensor_msgs/msg/LaserScan" : "nav_msgs/msg/Odometry");
    EXPECT_EQ(got[i].log_time, 1000 + i);
    EXPECT_EQ(got[i].data, Buf(3 + i, static_cast<std::uint8_t>(i)));
  }
}

TEST(McapCrc, KnownVector) {
  const std::string s = "123456789";
  EXPECT_EQ(mcap::crc32(mcap::Bytes(reinterpret_cast<const std::uint8_t*>(s.data()), s.size())), 0xCBF43926u);
  // Continuation equals one pass.
  const auto* p = reinterpret_cast<const std::uint8_t*>(s.data());
  EXPECT_EQ(mcap::crc32(mcap::Bytes(p + 4, 5), mcap::crc32(mcap::Bytes(p, 4))), 0xCBF43926u);
}

TEST(McapReader, UnchunkedRecords) {
  const Buf recs = sample_records();
  expect_sample(read_all(test::mcap_file({recs})));
}

class McapChunks : public ::testing::TestWithParam<const char*> {};

TEST_P(McapChunks, MessagesComeBackInFileOrder) {
  const Buf recs = sample_records();
  expect_sample(read_all(test::mcap_file({test::chunk_rec(GetParam(), recs)})));
}

TEST_P(McapChunks, SplitOverSeveralChunksWithIndexesBetween) {
  Buf a;
  Buf b;
  const Buf all = sample_records();
  // The schema and channel records and two messages in the first chunk.
  std::size_t pos = 0;
  int k = 0;
  while (pos < all.size()) {
    mcap::RecordView r;
    std::size_t n = 0;
    ASSERT_EQ(mcap::split_record(mcap::Bytes(all.data() + pos, all.size() - pos), r, n), mcap::Parse::kOk);
    Buf& dst = k < 6 ? a : b;
    dst.insert(dst.end(), all.begin() + static_cast<std::ptrdiff_t>(pos),
               all.begin() + static_cast<std::ptrdiff_t>(pos + n));
    pos += n;
    ++k;
  }
  Buf index;  // a Message Index record between chunks must be skipped
  test::le(index, 1, 2);
  test::le(index, 0, 4);
  expect_sample(read_all(test::mcap_file({test::chunk_rec(GetParam(), a), test::record(0x07, index),
                                          test::chunk_rec(GetParam(), b, false)})));
}

TEST_P(McapChunks, BadChunkCrcIsOneError) {
  Buf chunk = test::chunk_rec(GetParam(), sample_records());
  // The CRC sits after the three u64 times/size: byte 9 + 24.
  chunk[9 + 24] ^= 0x01;
  const BagError e = read_error(test::mcap_file({chunk}));
  EXPECT_EQ(e.code(), BagErrc::kCorrupt);
  EXPECT_NE(std::string(e.what()).find("test.mcap: offset 41"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("CRC mismatch"), std::string::npos) << e.what();
}

INSTANTIATE_TEST_SUITE_P(Compression, McapChunks, ::testing::Values("", "lz4", "zstd"));

TEST(McapReader, CorruptCompressedStream) {
  for (const char* how : {"lz4", "zstd"}) {
    Buf chunk = test::chunk_rec(how, sample_records());
    chunk[chunk.size() - 6] ^= 0xFF;  // inside the compressed bytes
    const BagError e = read_error(test::mcap_file({chunk}));
    EXPECT_EQ(e.code(), BagErrc::kCorrupt) << how << ": " << e.what();
  }
}

TEST(McapReader, UnknownCompressionIsUnsupported) {
  const BagError e = read_error(test::mcap_file({test::chunk_rec("brotli", sample_records())}));
  EXPECT_EQ(e.code(), BagErrc::kUnsupported);
  EXPECT_NE(std::string(e.what()).find("'brotli'"), std::string::npos) << e.what();
}

TEST(McapReader, DataSectionCrc) {
  Buf f = test::mcap_file({sample_records()});
  EXPECT_NO_THROW(read_all(f));
  f[8 + 9 + 14] ^= 0x20;  // inside the Header's library string: CRC only
  const BagError e = read_error(f);
  EXPECT_EQ(e.code(), BagErrc::kCorrupt);
  EXPECT_NE(std::string(e.what()).find("data section CRC"), std::string::npos) << e.what();
  // Zero means "not stored": accepted.
  Buf g = test::mcap_file({sample_records()}, false);
  g[8 + 9 + 14] ^= 0x20;
  EXPECT_NO_THROW(read_all(g));
}

TEST(McapReader, SummaryCrc) {
  const std::vector<Buf> summary{test::schema_rec(1, "sensor_msgs/msg/LaserScan"), test::channel_rec(1, 1, "/scan")};
  Buf f = test::mcap_file({sample_records()}, true, summary);
  EXPECT_NO_THROW(read_all(f));
  f[f.size() - 8 - 29 - 3] ^= 0x01;  // last byte of the summary's channel record
  const BagError e = read_error(f);
  EXPECT_EQ(e.code(), BagErrc::kCorrupt);
  EXPECT_NE(std::string(e.what()).find("summary CRC"), std::string::npos) << e.what();
}

TEST(McapReader, EveryTruncationIsOneBagError) {
  const Buf f = test::mcap_file({test::chunk_rec("zstd", sample_records())});
  for (std::size_t n = 0; n < f.size(); ++n) {
    const Buf cut(f.begin(), f.begin() + static_cast<std::ptrdiff_t>(n));
    try {
      (void)read_all(cut);
      ADD_FAILURE() << "truncated to " << n << " bytes was accepted";
    } catch (const BagError& e) {
      EXPECT_NE(std::string(e.what()).find("test.mcap"), std::string::npos);
    }
  }
}

TEST(McapReader, BadMagicAndVersion) {
  Buf f = test::mcap_file({sample_records()});
  f[1] = 'X';
  EXPECT_EQ(read_error(f).code(), BagErrc::kFormat);
  f[1] = 'M';
  f[5] = '1';
  const BagError e = read_error(f);
  EXPECT_EQ(e.code(), BagErrc::kUnsupported);
  EXPECT_NE(std::string(e.what()).find("major version"), std::string::npos);
}

TEST(McapReader, MessageOnUnknownChannel) {
  const Buf m = test::message_rec(7, 0, 1, Buf{1, 2});
  const BagError e = read_error(test::mcap_file({m}));
  EXPECT_EQ(e.code(), BagErrc::kCorrupt);
  EXPECT_NE(std::string(e.what()).find("unknown channel 7"), std::string::npos) << e.what();
}

TEST(McapReader, ChannelWithUnknownSchema) {
  const BagError e = read_error(test::mcap_file({test::channel_rec(1, 9, "/scan")}));
  EXPECT_EQ(e.code(), BagErrc::kCorrupt);
  EXPECT_NE(std::string(e.what()).find("unknown schema 9"), std::string::npos) << e.what();
}

TEST(McapReader, ChunkClaimingHugeSizeIsRejectedWithoutAllocating) {
  Buf chunk = test::chunk_rec("zstd", sample_records());
  for (int i = 0; i < 8; ++i) chunk[9 + 16 + static_cast<std::size_t>(i)] = 0xFF;  // uncompressed_size
  const BagError e = read_error(test::mcap_file({chunk}));
  EXPECT_EQ(e.code(), BagErrc::kCorrupt);
  EXPECT_NE(std::string(e.what()).find("limit"), std::string::npos) << e.what();
}

TEST(McapReader, UnknownOpcodesAreSkipped) {
  Buf recs = sample_records();
  const Buf odd = test::record(0x80, Buf{1, 2, 3});
  recs.insert(recs.begin(), odd.begin(), odd.end());
  expect_sample(read_all(test::mcap_file({recs})));
}

TEST(McapSplit, LengthPastEndIsTruncated) {
  Buf r = test::record(0x05, Buf(10, 0));
  mcap::RecordView v;
  std::size_t n = 0;
  EXPECT_EQ(mcap::split_record(mcap::Bytes(r.data(), r.size()), v, n), mcap::Parse::kOk);
  EXPECT_EQ(n, r.size());
  EXPECT_EQ(mcap::split_record(mcap::Bytes(r.data(), r.size() - 1), v, n), mcap::Parse::kTruncated);
  r[8] = 0xFF;  // length's top byte
  EXPECT_EQ(mcap::split_record(mcap::Bytes(r.data(), r.size()), v, n), mcap::Parse::kTruncated);
}

}  // namespace
}  // namespace agriloc::bag
