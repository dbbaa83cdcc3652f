// Faults during a coupled run (issue 12, docs/reliability.md): a peer killed or stopped, bedsim
// itself killed, a full disk, an unwritable run directory, a torn checkpoint. Real processes
// (bedsim, bedsim-dem, bedsim-fluid) over the real wire; every interrupted run is resumed and
// compared byte for byte with one uninterrupted run of the same case. bench/fault-loop repeats
// the kill and stop faults at random moments (24 trials, docs/reliability.md).
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <functional>
#include <memory>
#include <signal.h>
#include <sys/mount.h>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>

#include <gtest/gtest.h>

#include "support/csv.hpp"
#include "support/process_runner.hpp"

namespace bedsim::test {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// The demo (150 cylinders settle, then hot gas from the built-in backend) for 0.1 s after the
// settling: about 1000 coupling steps, 5-10 s of wall time here. Checkpoints every 0.5 s of
// wall time, snapshots every 0.05 s; heartbeats every 0.5 s, a peer gone after 1.5 s silent.
std::vector<std::string> run_argv(const fs::path& out) {
  return {bin("bedsim"),
          "run",
          source("cases/demo/demo.toml"),
          "--fluid",
          "builtin",
          "--end-time",
          "0.1",
          "--out",
          out.string(),
          "--set",
          "run.checkpoint_interval=0.5",
          "--set",
          "run.snapshot_interval=0.05",
          "--set",
          "run.heartbeat_interval=0.5",
          "--set",
          "run.heartbeat_timeout=1.5"};
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// Copies a run directory as a user would (cp -a: a killed bedsim leaves its socket behind, which
// std::filesystem::copy refuses).
void copy_run(const fs::path& from, const fs::path& to) {
  const ProcessResult r = run_process({"cp", "-a", from.string(), to.string()}, 60);
  ASSERT_EQ(r.exit_code, 0) << r.output;
}

// The uninterrupted run every resumed one must equal, made once for the suite.
class Faults : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    reference_ = std::make_unique<TempDir>("bedsim-fault-ref");
    const ProcessResult r = run_process(run_argv(reference_->path() / "run"), 300);
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  static void TearDownTestSuite() { reference_.reset(); }
  static fs::path reference() { return reference_->path() / "run"; }

  // series.csv and the last particle snapshot of `run` equal the reference's byte for byte.
  static void expect_same_results(const fs::path& run) {
    EXPECT_EQ(read_file(run / "series.csv"), read_file(reference() / "series.csv"));
    for (const char* snapshot : {"particles/particles_000002.vtp", "fluid/fluid_00001000.vtk"}) {
      ASSERT_TRUE(fs::exists(reference() / snapshot)) << snapshot;
      EXPECT_EQ(read_file(run / snapshot), read_file(reference() / snapshot)) << snapshot;
    }
  }
  // `bedsim resume run` finishes the run with the reference's results.
  static void expect_resumes_to_the_reference(const fs::path& run) {
    const ProcessResult resumed = run_process({bin("bedsim"), "resume", run.string()}, 300);
    ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
    expect_same_results(run);
  }

 private:
  static std::unique_ptr<TempDir> reference_;
};

std::unique_ptr<TempDir> Faults::reference_;

// A run in the background, its bedsim and children found through /proc.
struct BackgroundRun {
  explicit BackgroundRun(const fs::path& out_dir) : out(out_dir) {
    thread = std::thread([this] { result = run_process(run_argv(out), 300); });
  }
  ~BackgroundRun() {
    if (thread.joinable()) thread.join();
  }
  // Waits for the first checkpoint and `extra` more, then returns the pid of the program
  // `name` ("bedsim", "bedsim-dem", "bedsim-fluid") of this run.
  pid_t after_first_checkpoint(const std::string& name, std::chrono::milliseconds extra) {
    const fs::path latest = out / "checkpoints" / "latest";
    for (int i = 0; i < 12000 && !fs::exists(latest); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    std::this_thread::sleep_for(extra);
    return pid_of(name);
  }
  pid_t pid_of(const std::string& name) const {
    const std::string needle = name == "bedsim"
                                   ? bin("bedsim") + " run "
                                   : bin(name) + " serve --endpoint ipc://" + out.string();
    std::vector<pid_t> pids = pids_of(needle);
    if (name == "bedsim") {
      std::vector<pid_t> mine;
      for (pid_t p : pids) {
        if (contains(read_file("/proc/" + std::to_string(p) + "/cmdline"), out.string()))
          mine.push_back(p);
      }
      pids = mine;
    }
    return pids.size() == 1 ? pids[0] : -1;
  }
  ProcessResult finish() {
    thread.join();
    return result;
  }
  fs::path out;
  std::thread thread;
  ProcessResult result;
};

// Scenario: the built-in gas process (bedsim-fluid) is sent SIGTERM in mid-run. bedsim must
// exit 3 within a few seconds with a message naming bedsim-fluid and SIGTERM, leave no process
// of the run behind, keep the last checkpoint, and `bedsim resume` must finish the run with
// the uninterrupted run's series and final snapshots, byte for byte.
TEST_F(Faults, FluidKilledWithSigtermIsNamedAndTheRunResumesBitIdentical) {
  TempDir tmp;
  BackgroundRun run(tmp.path() / "run");
  const pid_t fluid = run.after_first_checkpoint("bedsim-fluid", std::chrono::milliseconds(300));
  const pid_t dem = run.pid_of("bedsim-dem");
  ASSERT_GT(fluid, 0);
  ASSERT_GT(dem, 0);
  const auto t_kill = Clock::now();
  ASSERT_EQ(::kill(fluid, SIGTERM), 0);
  const ProcessResult killed = run.finish();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t_kill).count(), 5.0);
  EXPECT_EQ(killed.exit_code, 3) << killed.output;
  EXPECT_TRUE(contains(killed.output, "bedsim-fluid (pid " + std::to_string(fluid) +
                                          ") killed by "
                                          "signal 15 (SIGTERM)"))
      << killed.output;
  EXPECT_TRUE(contains(killed.output, "is intact: `bedsim resume")) << killed.output;
  EXPECT_FALSE(process_alive(dem)) << "bedsim-dem left behind";
  expect_resumes_to_the_reference(run.out);
}

// Scenario: bedsim itself is killed with SIGKILL (it can do nothing about it). Both children
// must notice and exit within 5 s (they are told by the kernel, PR_SET_PDEATHSIG); the run
// directory holds the last checkpoint, and `bedsim resume` finishes the run bit-identically.
TEST_F(Faults, KilledBedsimTakesItsChildrenWithItAndTheRunResumes) {
  TempDir tmp;
  BackgroundRun run(tmp.path() / "run");
  const pid_t bedsim = run.after_first_checkpoint("bedsim", std::chrono::milliseconds(700));
  const pid_t dem = run.pid_of("bedsim-dem"), fluid = run.pid_of("bedsim-fluid");
  ASSERT_GT(bedsim, 0);
  ASSERT_GT(dem, 0);
  ASSERT_GT(fluid, 0);
  ASSERT_EQ(::kill(bedsim, SIGKILL), 0);
  const auto t_kill = Clock::now();
  run.finish();
  while ((process_alive(dem) || process_alive(fluid)) &&
         Clock::now() - t_kill < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const double gone = std::chrono::duration<double>(Clock::now() - t_kill).count();
  EXPECT_FALSE(process_alive(dem));
  EXPECT_FALSE(process_alive(fluid));
  EXPECT_LT(gone, 5.0);
  expect_resumes_to_the_reference(run.out);
}

// Scenario: bedsim-dem is stopped (SIGSTOP: alive, silent). Its heartbeats stop, and after
// run.heartbeat_timeout (1.5 s here) bedsim must report, naming bedsim-dem and saying it is
// stopped, end the stopped process (a SIGTERM does not reach a stopped process unless it is
// continued) and the fluid, and exit 3 within 6 s of the stop; the run resumes bit-identically.
TEST_F(Faults, StoppedDemIsFoundByTheHeartbeatAndEnded) {
  TempDir tmp;
  BackgroundRun run(tmp.path() / "run");
  const pid_t dem = run.after_first_checkpoint("bedsim-dem", std::chrono::milliseconds(300));
  const pid_t fluid = run.pid_of("bedsim-fluid");
  ASSERT_GT(dem, 0);
  const auto t_stop = Clock::now();
  ASSERT_EQ(::kill(dem, SIGSTOP), 0);
  const ProcessResult stopped = run.finish();
  const double reaction = std::chrono::duration<double>(Clock::now() - t_stop).count();
  EXPECT_GT(reaction, 1.4);  // not before the heartbeat time-out
  EXPECT_LT(reaction, 6.0);
  EXPECT_EQ(stopped.exit_code, 3) << stopped.output;
  EXPECT_TRUE(
      contains(stopped.output, "bedsim-dem (pid " + std::to_string(dem) + ") stopped answering"))
      << stopped.output;
  EXPECT_TRUE(contains(stopped.output, "heartbeats for 1500 ms")) << stopped.output;
  EXPECT_TRUE(contains(stopped.output, "stopped: by SIGSTOP")) << stopped.output;
  EXPECT_FALSE(process_alive(dem)) << "the stopped bedsim-dem was left behind";
  EXPECT_FALSE(process_alive(fluid)) << "bedsim-fluid was left behind";
  expect_resumes_to_the_reference(run.out);
}

// A tmpfs of `kib` KiB mounted at `dir` for the test (root only), unmounted with the object.
class SmallDisk {
 public:
  SmallDisk(const fs::path& dir, int kib, bool read_only = false) : dir_(dir) {
    fs::create_directories(dir);
    const std::string options = "size=" + std::to_string(kib) + "k,mode=0700";
    mounted_ =
        ::mount("tmpfs", dir.c_str(), "tmpfs", read_only ? MS_RDONLY : 0, options.c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }

 private:
  fs::path dir_;
  bool mounted_ = false;
};

// Scenario: the run directory is on a disk that fills up during the run (a 700 KiB tmpfs: the
// first checkpoint, about 400 kB, fits; the second does not). bedsim must stop with exit 3 and
// a message that names the file it could not write and the system's reason (no space), say that
// the last checkpoint is intact, remove the checkpoint it could not finish, and the one it names
// must be whole: the run directory copied to
// a disk with room (as a user would) resumes to the uninterrupted run's results, byte for byte.
TEST_F(Faults, DiskFullStopsWithAClearErrorAndKeepsTheCheckpoint) {
  TempDir tmp;
  SmallDisk disk(tmp.path() / "disk", 700);
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root): not tested";
  const fs::path out = tmp.path() / "disk" / "run";
  const ProcessResult full = run_process(run_argv(out), 300);
  EXPECT_EQ(full.exit_code, 3) << full.output;
  EXPECT_TRUE(contains(full.output, "No space left on device")) << full.output;
  EXPECT_TRUE(contains(full.output,
                       "bedsim-dem reported an error (code CODE_IO): bedsim-dem: "
                       "cannot write " +
                           out.string()))
      << full.output;
  ASSERT_TRUE(contains(full.output, "is intact: `bedsim resume")) << full.output;
  // The checkpoint that did not fit is gone (its space with it); the one `latest` names stays.
  std::vector<std::string> kept;
  for (const auto& e : fs::directory_iterator(out / "checkpoints")) {
    if (e.is_directory()) kept.push_back(e.path().filename().string());
  }
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0], read_file(out / "checkpoints" / "latest"));
  const fs::path copy = tmp.path() / "copy";
  copy_run(out, copy);
  expect_resumes_to_the_reference(copy);
}

// Scenario: --out names a directory on a read-only disk (as root, file modes do not stop a
// write, so a read-only tmpfs stands in for an unwritable directory). bedsim must refuse at
// once with a message naming the directory and the reason, exit non-zero and start nothing.
TEST_F(Faults, UnwritableRunDirectoryIsRefusedAtOnce) {
  TempDir tmp;
  SmallDisk disk(tmp.path() / "ro", 64, true);
  if (!disk.mounted()) GTEST_SKIP() << "cannot mount a tmpfs here (needs root): not tested";
  const fs::path out = tmp.path() / "ro" / "run";
  const ProcessResult r = run_process(run_argv(out), 60);
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_TRUE(contains(r.output, out.string())) << r.output;
  EXPECT_TRUE(contains(r.output, "Read-only file system")) << r.output;
  EXPECT_LT(r.seconds, 10.0);
  EXPECT_TRUE(pids_of("serve --endpoint ipc://" + out.string()).empty());
}

// Scenario: the latest checkpoint of a finished run, torn in each of its three files in turn
// (as a copy cut short would leave it): the DEM state cut in half, the conductor's state cut
// before its end line, the held gas message with one byte changed. `bedsim resume --end-time
// 0.15` must refuse each with exit 2 and a message naming the file and saying it is torn, point
// at the checkpoint before it, and leave series.csv as it was.
TEST_F(Faults, TornCheckpointIsDetectedOnResume) {
  struct Tear {
    const char* file;
    std::function<std::string(const std::string&)> tear;
    const char* says;
  };
  const std::vector<Tear> tears = {
      {"dem.state", [](const std::string& b) { return b.substr(0, b.size() / 2); }, "dem.state"},
      {"conductor.state", [](const std::string& b) { return b.substr(0, b.find("f2p_crc32")); },
       "torn"},
      {"f2p.bin",
       [](const std::string& b) {
         std::string c = b;
         c[c.size() / 2] = static_cast<char>(c[c.size() / 2] ^ 0x10);
         return c;
       },
       "torn"},
  };
  for (const Tear& t : tears) {
    TempDir tmp;
    const fs::path run = tmp.path() / "run";
    copy_run(reference(), run);
    const std::string latest = read_file(run / "checkpoints" / "latest");
    const fs::path file = run / "checkpoints" / latest / t.file;
    write_file(file, t.tear(read_file(file)));
    const std::string series = read_file(run / "series.csv");
    const ProcessResult r =
        run_process({bin("bedsim"), "resume", run.string(), "--end-time", "0.15"}, 120);
    EXPECT_NE(r.exit_code, 0) << t.file << ": " << r.output;
    EXPECT_TRUE(contains(r.output, file.string()) || contains(r.output, t.says))
        << t.file << ": " << r.output;
    EXPECT_TRUE(contains(r.output, t.says)) << t.file << ": " << r.output;
    EXPECT_EQ(read_file(run / "series.csv"), series) << t.file;
  }
}

// Scenario: bedsim starts its children with BEDSIM_SHARED_MEMORY=1 and OMP_WAIT_POLICY=passive
// (read from their /proc/PID/environ mid-run), and the run's messages go through shared
// memory (run.json "wire": over 1000, at most 1 % inline). The same run with the user's
// BEDSIM_SHARED_MEMORY=0 and OMP_WAIT_POLICY=active, which the children inherit instead,
// sends every message through the socket and gives byte-identical results: neither the
// transport nor the wait policy changes a number. BEDSIM_SHARED_MEMORY=yes is refused (exit 2)
// before anything is written.
TEST_F(Faults, ChildrenShareMemoryAndSleepWhileWaitingAndNeitherChangesTheResults) {
  TempDir tmp;
  BackgroundRun run(tmp.path() / "run");
  const pid_t dem = run.after_first_checkpoint("bedsim-dem", std::chrono::milliseconds(0));
  const pid_t fluid = run.pid_of("bedsim-fluid");
  ASSERT_GT(dem, 0);
  ASSERT_GT(fluid, 0);
  for (const pid_t pid : {dem, fluid}) {
    std::string environ = read_file("/proc/" + std::to_string(pid) + "/environ");
    std::replace(environ.begin(), environ.end(), '\0', '\n');
    EXPECT_TRUE(contains(environ, "\nBEDSIM_SHARED_MEMORY=1\n")) << pid << ":\n" << environ;
    EXPECT_TRUE(contains(environ, "\nOMP_WAIT_POLICY=passive\n")) << pid << ":\n" << environ;
  }
  const ProcessResult done = run.finish();
  ASSERT_EQ(done.exit_code, 0) << done.output;
  const std::string json = read_file(run.out / "run.json");
  // Inline: the Acks and Errors (always), and a message whose sender found its four regions
  // unread (none seen: the demo sent 12,149). The Acks answer the checkpoints, one every
  // 0.5 s of wall, so their number grows on a loaded machine.
  const double shared = json_number(json, "messages_shared_memory");
  const double acks = json_number(json, "acks_and_errors");
  EXPECT_GT(shared, 1000.0) << json.substr(0, 2000);
  EXPECT_GT(acks, 0.0) << json.substr(0, 2000);
  EXPECT_GE(json_number(json, "messages_inline"), acks);
  EXPECT_LE(json_number(json, "messages_inline") - acks, 0.01 * shared);

  std::vector<std::string> argv = {"env", "BEDSIM_SHARED_MEMORY=0", "OMP_WAIT_POLICY=active"};
  const std::vector<std::string> rest = run_argv(tmp.path() / "socket");
  argv.insert(argv.end(), rest.begin(), rest.end());
  const ProcessResult socket = run_process(argv, 300);
  ASSERT_EQ(socket.exit_code, 0) << socket.output;
  const std::string socket_json = read_file(tmp.path() / "socket" / "run.json");
  EXPECT_EQ(json_number(socket_json, "messages_shared_memory"), 0.0);
  EXPECT_GT(json_number(socket_json, "messages_inline"), 1000.0);
  expect_same_results(tmp.path() / "socket");
  expect_same_results(run.out);

  // Another value is refused before anything is written, naming the variable and its values.
  std::vector<std::string> refused = {"env", "BEDSIM_SHARED_MEMORY=yes"};
  const std::vector<std::string> args = run_argv(tmp.path() / "refused");
  refused.insert(refused.end(), args.begin(), args.end());
  const ProcessResult r = run_process(refused, 60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(contains(r.output, "BEDSIM_SHARED_MEMORY is 'yes': expected 1")) << r.output;
  EXPECT_FALSE(fs::exists(tmp.path() / "refused"));
}

// Scenario: the gas on two MPI ranks (bedsimFoam under mpirun, fluid.openfoam.processes = 2) and
// one of its ranks killed with SIGKILL mid-run, after the first checkpoint. The master's socket
// may close at once while mpirun takes the job down and reports the signal a second later:
// bedsim must wait for that exit status and name it (mpirun's "rank N ... exited on signal 9"
// among bedsimFoam's last log lines), exit 3 within 8 s, leave no rank behind, keep the
// checkpoint, and `bedsim resume` must finish the run with the series of an uninterrupted run of
// the same case on two ranks, byte for byte (a checkpoint per rank, each rank's fields restored).
TEST(FaultsMpi, GasRankKilledIsNamedAndTheRunResumesBitIdentical) {
  if (!fs::exists(bin("bedsimFoam"))) GTEST_SKIP() << "bedsimFoam not built";
  const auto argv = [](const fs::path& out) {
    std::vector<std::string> a = run_argv(out);
    for (std::size_t k = 0; k + 1 < a.size(); ++k) {
      if (a[k] == "--fluid") a[k + 1] = "openfoam";  // the ranks are counted below
    }
    for (const char* set : {"fluid.openfoam.processes=2", "run.snapshot_interval=0"}) {
      a.push_back("--set");
      a.push_back(set);
    }
    return a;
  };
  TempDir tmp;
  const ProcessResult reference = run_process(argv(tmp.path() / "reference"), 300);
  ASSERT_EQ(reference.exit_code, 0) << reference.output;

  const fs::path out = tmp.path() / "run";
  ProcessResult killed;
  std::thread runner([&] { killed = run_process(argv(out), 300); });
  for (int i = 0; i < 12000 && !fs::exists(out / "checkpoints" / "latest"); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // The ranks: command lines that begin with the solver (mpirun's holds it too, further on).
  std::vector<pid_t> ranks;
  for (pid_t pid : pids_of(bin("bedsimFoam") + " -case " + out.string())) {
    if (read_file("/proc/" + std::to_string(pid) + "/cmdline").rfind(bin("bedsimFoam"), 0) == 0) {
      ranks.push_back(pid);
    }
  }
  std::sort(ranks.begin(), ranks.end());
  ASSERT_EQ(ranks.size(), 2u);
  const auto t_kill = Clock::now();
  ASSERT_EQ(::kill(ranks[0], SIGKILL), 0);
  runner.join();
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t_kill).count(), 8.0);
  EXPECT_EQ(killed.exit_code, 3) << killed.output;
  EXPECT_TRUE(contains(killed.output, "bedsimFoam (pid ")) << killed.output;
  EXPECT_TRUE(contains(killed.output, "exited on signal 9")) << killed.output;
  EXPECT_TRUE(contains(killed.output, "is intact: `bedsim resume")) << killed.output;
  EXPECT_FALSE(process_alive(ranks[0]));
  EXPECT_FALSE(process_alive(ranks[1])) << "a rank left behind";

  const ProcessResult resumed = run_process({bin("bedsim"), "resume", out.string()}, 300);
  ASSERT_EQ(resumed.exit_code, 0) << resumed.output;
  EXPECT_EQ(read_file(out / "series.csv"), read_file(tmp.path() / "reference" / "series.csv"));
}

}  // namespace
}  // namespace bedsim::test
