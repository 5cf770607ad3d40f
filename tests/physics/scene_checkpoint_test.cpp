// Kill and resume through checkpoint files: a run that writes a checkpoint file
// now and then, is killed (between checkpoints, and once in the middle of
// writing one), and is resumed from its last complete file by a fresh world
// built by the same code, ends with the same bits as a run that never stopped.
// (scene_ prefix: tube_scene links both the World and the checkpoint files.)
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>

#include "checkpoint_scene.hpp"
#include "io/checkpoint_file.hpp"

namespace tube::phys {
namespace {

namespace fs = std::filesystem;

const auto* kSerial = ::testing::AddGlobalTestEnvironment(new SerialScenes);

class CheckpointResume : public PhysicsTest {
 protected:
  void SetUp() override {
    PhysicsTest::SetUp();
    std::random_device rd;
    dir_ = fs::temp_directory_path() /
           ("tube-resume-test-" + std::to_string(::getpid()) + "-" + std::to_string(rd()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
    PhysicsTest::TearDown();
  }
  fs::path dir_;
};

const std::string& section(const CheckpointSections& s, const std::string& name) {
  for (const auto& [n, bytes] : s)
    if (n == name) return bytes;
  throw std::runtime_error("no section " + name);
}

TEST_F(CheckpointResume, KilledRunResumedFromItsLastFileIsBitIdentical) {
  constexpr int kTotal = 6000, kEvery = 1000, kKilledAt = 4321;
  const std::string path = (dir_ / "run.ckpt").string();

  auto reference = make_checkpoint_scene();
  reference->run(kTotal);

  {  // The run that gets killed: a checkpoint every kEvery steps...
    auto w = make_checkpoint_scene();
    while (w->step_count() + kEvery <= kKilledAt) {
      w->run(kEvery);
      write_checkpoint_file(path,
                            {{"world", w->save_state()},
                             {"driver", "{\"step\":" + std::to_string(w->step_count()) + "}"}});
    }
    w->run(kKilledAt - w->step_count());  // ...work after the last one is lost,
    // and it dies while writing the next one: a partial .tmp.
    const std::string next = w->save_state();
    std::ofstream(path + ".tmp", std::ios::binary) << next.substr(0, next.size() / 3);
  }

  auto resumed = make_checkpoint_scene();
  const CheckpointSections s = read_checkpoint_file(path);
  resumed->load_state(section(s, "world"));
  EXPECT_EQ(section(s, "driver"), "{\"step\":4000}");
  EXPECT_EQ(resumed->step_count(), 4000);
  resumed->run(kTotal - resumed->step_count());

  EXPECT_EQ(resumed->state_hash(), reference->state_hash());
  EXPECT_TRUE(resumed->save_state() == reference->save_state());
  EXPECT_EQ(resumed->broken_interfaces(), 2);
  EXPECT_EQ(resumed->stats().rebuilds, reference->stats().rebuilds);
  for (std::size_t k = 0; k < reference->walls().size(); ++k)
    EXPECT_EQ(resumed->walls()[k].force, reference->walls()[k].force);
}

// One flipped bit in a double of the state would load without complaint (any
// value is a valid position): the file's checksum is what refuses it.
TEST_F(CheckpointResume, OneFlippedBitInTheStateIsRefusedByTheFile) {
  const std::string path = (dir_ / "run.ckpt").string();
  auto w = make_checkpoint_scene();
  w->run(200);
  write_checkpoint_file(path, {{"world", w->save_state()}});
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  bytes[bytes.size() / 2] ^= 0x01;  // one bit of one double of the state
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  EXPECT_THROW(
      {
        try {
          read_checkpoint_file(path);
        } catch (const std::runtime_error& e) {
          EXPECT_NE(std::string(e.what()).find("checksum mismatch"), std::string::npos) << e.what();
          throw;
        }
      },
      std::runtime_error);
}

}  // namespace
}  // namespace tube::phys
