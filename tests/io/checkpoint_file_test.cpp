// Checkpoint container: sections round-trip byte for byte, a file is complete or
// absent, and every kind of bad file is a std::runtime_error naming it and what
// is wrong.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <stdexcept>
#include <string>

#include "temp_dir.hpp"
#include "io/checkpoint_file.hpp"

namespace tube {
namespace {

namespace fs = std::filesystem;

class CheckpointFileTest : public ::testing::Test {
 protected:
  std::string file(const std::string& name) const { return tmp_.file(name); }

  test::TempDir tmp_{"tube-ckpt-test"};
};

using test::read_text;

void spit(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// The message of the runtime_error thrown by reading `path` ("" = none thrown).
std::string read_error(const std::string& path) {
  try {
    read_checkpoint_file(path);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

CheckpointSections sample() {
  std::string binary;
  for (int k = 0; k < 1000; ++k) binary.push_back(static_cast<char>((k * 37) & 0xff));  // zeros too
  return {{"world", binary}, {"empty", ""}, {"", std::string("\0\0\x01", 3)}, {"driver", "{}"}};
}

TEST(Crc32, MatchesTheStandardCheckValue) {
  EXPECT_EQ(crc32("123456789", 9), 0xcbf43926u);  // the CRC-32/IEEE check value
  EXPECT_EQ(crc32("", 0), 0u);
}

TEST_F(CheckpointFileTest, RoundTripsEverySectionByteForByte) {
  const std::string p = file("a.ckpt");
  const CheckpointSections in = sample();
  write_checkpoint_file(p, in);
  EXPECT_EQ(read_checkpoint_file(p), in);
  EXPECT_FALSE(fs::exists(p + ".tmp"));
  // The documented layout: magic, version 1, count, ..., CRC of all before it.
  const std::string bytes = read_text(p);
  EXPECT_EQ(bytes.substr(0, 8), "TUBECKPT");
  EXPECT_EQ(bytes.substr(8, 8), std::string("\x01\0\0\0\x04\0\0\0", 8));
  const std::uint32_t crc = crc32(bytes.data(), bytes.size() - 4);
  EXPECT_EQ(bytes.substr(bytes.size() - 4),
            std::string({static_cast<char>(crc & 0xff), static_cast<char>((crc >> 8) & 0xff),
                         static_cast<char>((crc >> 16) & 0xff), static_cast<char>(crc >> 24)}));
  // No sections at all is a valid checkpoint too.
  write_checkpoint_file(p, {});
  EXPECT_TRUE(read_checkpoint_file(p).empty());
}

TEST_F(CheckpointFileTest, EveryTruncationIsAnError) {
  const std::string p = file("a.ckpt"), q = file("cut.ckpt");
  write_checkpoint_file(p, sample());
  const std::string bytes = read_text(p);
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    spit(q, bytes.substr(0, n));
    const std::string e = read_error(q);
    ASSERT_NE(e, "") << "a file cut to " << n << " bytes was accepted";
    EXPECT_NE(e.find("checkpoint '" + q + "'"), std::string::npos) << e;
  }
  spit(q, bytes.substr(0, 40));  // inside section 0's data
  EXPECT_NE(read_error(q).find("truncated at section 0"), std::string::npos) << read_error(q);
  spit(q, bytes.substr(0, bytes.size() - 2));
  EXPECT_NE(read_error(q).find("truncated"), std::string::npos) << read_error(q);
  spit(q, bytes + "x");
  EXPECT_NE(read_error(q).find("unexpected bytes"), std::string::npos) << read_error(q);
}

TEST_F(CheckpointFileTest, FlippedByteIsAChecksumMismatch) {
  const std::string p = file("a.ckpt");
  write_checkpoint_file(p, sample());
  const std::string good = read_text(p);
  // Any byte of a section's data, or of the checksum itself.
  for (std::size_t at : {std::size_t{40}, std::size_t{500}, good.size() - 1}) {
    std::string bad = good;
    bad[at] = static_cast<char>(bad[at] ^ 0x10);
    spit(p, bad);
    EXPECT_NE(read_error(p).find("checksum mismatch"), std::string::npos)
        << at << ": " << read_error(p);
  }
}

TEST_F(CheckpointFileTest, AbsurdLengthsAreRejectedWithoutAllocating) {
  const std::string p = file("a.ckpt");
  write_checkpoint_file(p, {{"world", "abc"}});
  const std::string good = read_text(p);
  std::string bad = good;
  bad.replace(12, 4, std::string("\xff\xff\xff\x7f", 4));  // section count ~2e9
  spit(p, bad);
  EXPECT_NE(read_error(p).find("truncated"), std::string::npos) << read_error(p);
  bad = good;
  bad.replace(16 + 4 + 5, 8, std::string("\0\0\0\0\0\0\0\x40", 8));  // data length 2^62
  spit(p, bad);
  EXPECT_NE(read_error(p).find("truncated at section 0"), std::string::npos) << read_error(p);
}

TEST_F(CheckpointFileTest, WrongMagicVersionOrMissingFile) {
  const std::string p = file("a.ckpt");
  spit(p, "HDF5 or anything else, long enough to hold a header");
  EXPECT_NE(read_error(p).find("not a tube-dem checkpoint"), std::string::npos) << read_error(p);
  spit(p, "");
  EXPECT_NE(read_error(p).find("not a tube-dem checkpoint"), std::string::npos) << read_error(p);
  write_checkpoint_file(p, sample());
  std::string bytes = read_text(p);
  bytes[8] = 2;
  spit(p, bytes);
  EXPECT_NE(read_error(p).find("format version 2 not supported"), std::string::npos)
      << read_error(p);
  const std::string missing = file("nope.ckpt");
  EXPECT_NE(read_error(missing).find("checkpoint '" + missing + "': cannot open"),
            std::string::npos)
      << read_error(missing);
  EXPECT_NE(read_error(tmp_.path().string()), "");  // a directory
}

TEST_F(CheckpointFileTest, LeftoverTmpNeverReplacesAGoodFile) {
  const std::string p = file("a.ckpt");
  const CheckpointSections good = sample();
  write_checkpoint_file(p, good);
  // A run killed while writing leaves a partial .tmp: reads ignore it.
  spit(p + ".tmp", read_text(p).substr(0, 30));
  EXPECT_EQ(read_checkpoint_file(p), good);
  // A write that cannot complete (here the .tmp cannot be created) leaves the
  // good file as it was.
  fs::remove(p + ".tmp");
  fs::create_directory(p + ".tmp");
  EXPECT_THROW(write_checkpoint_file(p, {{"world", "new"}}), std::runtime_error);
  EXPECT_EQ(read_checkpoint_file(p), good);
  EXPECT_TRUE(fs::is_directory(p + ".tmp"));  // not ours: left alone
  fs::remove(p + ".tmp");
  // A rename that fails (the target is a directory) removes its .tmp.
  const std::string d = file("dir.ckpt");
  fs::create_directory(d);
  EXPECT_THROW(write_checkpoint_file(d, good), std::runtime_error);
  EXPECT_FALSE(fs::exists(d + ".tmp"));
  // A stale partial .tmp is simply overwritten by the next complete write.
  spit(p + ".tmp", "partial");
  const CheckpointSections next = {{"world", "next"}};
  write_checkpoint_file(p, next);
  EXPECT_EQ(read_checkpoint_file(p), next);
  EXPECT_FALSE(fs::exists(p + ".tmp"));
  // Into a directory that does not exist: an error naming the path.
  EXPECT_THROW(write_checkpoint_file(file("no/such/dir/a.ckpt"), next), std::runtime_error);
}

}  // namespace
}  // namespace tube
