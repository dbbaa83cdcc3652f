// bedsim run over tcp (issue 12, docs/transport.md "Security"): loopback without keys; beyond
// loopback only with CURVE keys from `bedsim keys --curve`, which encrypt and authenticate the
// peers; the transport changes nothing in the results.
#include <filesystem>
#include <string>
#include <sys/stat.h>
#include <vector>

#include <gtest/gtest.h>

#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// The demo with the built-in gas for 5 ms after the settling (50 coupling steps).
std::vector<std::string> demo(const fs::path& out, const std::vector<std::string>& extra) {
  std::vector<std::string> argv = {bin("bedsim"),
                                   "run",
                                   source("cases/demo/demo.toml"),
                                   "--fluid",
                                   "builtin",
                                   "--end-time",
                                   "0.005",
                                   "--out",
                                   out.string(),
                                   "--set",
                                   "run.snapshot_interval=0"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

mode_t mode_of(const fs::path& p) {
  struct stat st {};
  return ::stat(p.c_str(), &st) == 0 ? (st.st_mode & 0777) : 0;
}

// Scenario: `bedsim keys --curve DIR` makes a private directory with a key pair for the hub,
// the DEM and the fluid, secret keys mode 0600; it will not overwrite a set (peers started
// with the old keys would be refused).
TEST(Transport, KeysAreMadePrivateAndNotOverwritten) {
  TempDir tmp;
  const fs::path keys = tmp.path() / "keys";
  const ProcessResult made = run_process({bin("bedsim"), "keys", "--curve", keys.string()}, 30);
  ASSERT_EQ(made.exit_code, 0) << made.output;
  EXPECT_EQ(mode_of(keys), 0700u);
  for (const char* who : {"hub", "dem", "fluid"}) {
    EXPECT_EQ(mode_of(keys / (std::string(who) + ".key")), 0600u) << who;
    EXPECT_EQ(mode_of(keys / (std::string(who) + ".pub")), 0644u) << who;
    EXPECT_FALSE(contains(read_file(keys / (std::string(who) + ".pub")), "secret =")) << who;
  }
  const std::string hub_key = read_file(keys / "hub.key");
  const ProcessResult again = run_process({bin("bedsim"), "keys", "--curve", keys.string()}, 30);
  EXPECT_EQ(again.exit_code, 2) << again.output;
  EXPECT_TRUE(contains(again.output, "holds keys already")) << again.output;
  EXPECT_EQ(read_file(keys / "hub.key"), hub_key);
}

// Scenario: listening on every interface (tcp://0.0.0.0) without --keys is refused before
// anything runs (exit 2, no run directory), saying what to give; with the keys of `bedsim keys
// --curve` the run completes, and its series equals byte for byte that of the same run over
// the default ipc socket and over tcp on loopback without keys.
TEST(Transport, BeyondLoopbackNeedsCurveKeysAndChangesNoResult) {
  TempDir tmp;
  const ProcessResult open =
      run_process(demo(tmp.path() / "open", {"--bind", "tcp://0.0.0.0:0"}), 60);
  EXPECT_EQ(open.exit_code, 2) << open.output;
  EXPECT_TRUE(contains(open.output, "listens beyond this machine: give --keys DIR")) << open.output;
  EXPECT_FALSE(fs::exists(tmp.path() / "open"));

  const fs::path keys = tmp.path() / "keys";
  ASSERT_EQ(run_process({bin("bedsim"), "keys", "--curve", keys.string()}, 30).exit_code, 0);
  const ProcessResult curve = run_process(
      demo(tmp.path() / "curve", {"--bind", "tcp://0.0.0.0:0", "--keys", keys.string()}), 300);
  ASSERT_EQ(curve.exit_code, 0) << curve.output;
  const ProcessResult loopback =
      run_process(demo(tmp.path() / "loopback", {"--bind", "tcp://127.0.0.1:0"}), 300);
  ASSERT_EQ(loopback.exit_code, 0) << loopback.output;
  const ProcessResult ipc = run_process(demo(tmp.path() / "ipc", {}), 300);
  ASSERT_EQ(ipc.exit_code, 0) << ipc.output;
  const std::string series = read_file(tmp.path() / "ipc" / "series.csv");
  EXPECT_FALSE(series.empty());
  EXPECT_EQ(read_file(tmp.path() / "curve" / "series.csv"), series);
  EXPECT_EQ(read_file(tmp.path() / "loopback" / "series.csv"), series);
}

// Scenario: a key set whose dem.pub belongs to another set (the hub authorizes a key the DEM
// does not hold): the DEM is refused at the CURVE handshake; bedsim exits 3 naming bedsim-dem
// and the refusal, and lists the refused key.
TEST(Transport, APeerWithAnUnauthorizedKeyIsRefusedAndReported) {
  TempDir tmp;
  const fs::path keys = tmp.path() / "keys", other = tmp.path() / "other";
  ASSERT_EQ(run_process({bin("bedsim"), "keys", "--curve", keys.string()}, 30).exit_code, 0);
  ASSERT_EQ(run_process({bin("bedsim"), "keys", "--curve", other.string()}, 30).exit_code, 0);
  fs::copy_file(other / "dem.pub", keys / "dem.pub", fs::copy_options::overwrite_existing);
  const ProcessResult r = run_process(
      demo(tmp.path() / "run", {"--bind", "tcp://0.0.0.0:0", "--keys", keys.string()}), 120);
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_TRUE(contains(r.output, "refused the dem peer's CURVE key")) << r.output;
  EXPECT_TRUE(contains(r.output, "bedsim: the hub refused a connection from")) << r.output;
}

// Scenario: a key set with the DEM's secret key readable by others is refused before anything
// runs (exit 2, no run directory), naming the file and the fix.
TEST(Transport, ASecretKeyOthersCanReadIsRefused) {
  TempDir tmp;
  const fs::path keys = tmp.path() / "keys";
  ASSERT_EQ(run_process({bin("bedsim"), "keys", "--curve", keys.string()}, 30).exit_code, 0);
  fs::permissions(keys / "dem.key", fs::perms::others_read, fs::perm_options::add);
  const ProcessResult r = run_process(
      demo(tmp.path() / "run", {"--bind", "tcp://127.0.0.1:0", "--keys", keys.string()}), 60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(contains(r.output, (keys / "dem.key").string())) << r.output;
  EXPECT_TRUE(contains(r.output, "chmod 600")) << r.output;
  EXPECT_FALSE(fs::exists(tmp.path() / "run"));
}

}  // namespace
}  // namespace bedsim::test
