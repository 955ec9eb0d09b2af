// voxrig: rig and animate voxel volumes through their skeleton.
// main() only parses, dispatches, catches and maps errors to exit codes:
//   0 success, 2 usage error, 3 bad input data, 4 file I/O failure, 130 interrupted (SIGINT or
//   SIGTERM), 1 internal error.
#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>
#include <new>
#include <optional>

#include "common.hpp"
#include "voxrig/core/atomic_file.hpp"
#include "voxrig/core/error.hpp"
#include "voxrig/core/memory.hpp"
#include "voxrig/core/progress.hpp"

#ifndef VOXRIG_VERSION
#define VOXRIG_VERSION "0.1.0"
#endif

namespace {
int fail(int code, const char* what) {
  // A step that failed because Ctrl-C killed its helper (ffmpeg) was interrupted, not broken.
  if (voxrig::stop_requested()) code = 130, what = "interrupted";
  std::fprintf(stderr, "voxrig: error: %s\n", what);
  return code;
}

// Ctrl-C (SIGINT) and SIGTERM ask the running step to stop at its next check (within a fraction
// of a second): it unwinds, staged files are removed, earlier outputs stay as they were, and the
// exit status is 130. A second signal ends the process at once (the default action).
extern "C" void on_stop_signal(int) { voxrig::request_stop(); }

// Some steps run in code that never checks (ITK reading or writing a 512 MB volume, a zip, a
// codec): they would go on for a minute after Ctrl-C and then replace the output. A watchdog
// gives the running step 0.6 s to unwind through its own checks; past that it removes this
// process's staging (after any commit in progress: earlier outputs stay whole) and ends the
// process with 130. Commands that handle the stop themselves (the editor) turn it off.
std::atomic<bool> g_finished{false};

void start_stop_watchdog() {
  std::thread([] {
    while (!voxrig::stop_requested()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
    if (g_finished || !voxrig::cli::hard_stop_enabled()) return;
    voxrig::remove_all_staging();
    static const char msg[] = "voxrig: error: interrupted\n";
    (void)!::write(2, msg, sizeof msg - 1);
    ::_exit(130);
  }).detach();
}

void install_stop_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}
}  // namespace

int run_cli(int argc, char** argv) {
  voxrig::enable_input_protection();  // -o may never name a file this command reads
  CLI::App app{"voxrig " VOXRIG_VERSION
               " - rig and animate voxel volumes through their skeleton (volume domain only)"};
  app.set_version_flag("--version", VOXRIG_VERSION);
  app.require_subcommand(1, 1);
  // Global options may follow the subcommand: 'voxrig info x.nrrd --max-memory 2G'.
  app.fallthrough();
  std::string max_memory;
  app.add_option("--max-memory", max_memory,
                 "memory budget for voxel data (e.g. 8G, 512M); default 90% of RAM. Also VOXRIG_MAX_MEMORY")
      ->envname("VOXRIG_MAX_MEMORY")
      ->each([](const std::string& v) { voxrig::set_memory_budget(voxrig::parse_bytes(v)); });
  // Every output is identical for any thread count; --threads 1 makes a run single-threaded.
  static std::optional<tbb::global_control> threads;
  app.add_option("--threads", "worker threads (default: all cores). Also VOXRIG_THREADS")
      ->envname("VOXRIG_THREADS")
      ->check(CLI::Range(1, 1024))
      ->each([](const std::string& v) {
        threads.emplace(tbb::global_control::max_allowed_parallelism, std::size_t(std::stoi(v)));
      });
  app.footer(
      "Exit status: 0 success, 2 usage error, 3 bad input data, 4 file I/O failure, 130 interrupted.\n"
      "Run 'voxrig demo' for the whole pipeline on the built-in insect.");
  voxrig::cli::register_generate(app);
  voxrig::cli::register_info(app);
  voxrig::cli::register_distance(app);
  voxrig::cli::register_skeleton(app);
  voxrig::cli::register_reconstruct(app);
  voxrig::cli::register_compare(app);
  voxrig::cli::register_rig(app);
  voxrig::cli::register_joints(app);
  voxrig::cli::register_pose(app);
  voxrig::cli::register_animate(app);
  voxrig::cli::register_export(app);
  voxrig::cli::register_convert(app);
  voxrig::cli::register_compress(app);
  voxrig::cli::register_smooth(app);
  voxrig::cli::register_model(app);
  voxrig::cli::register_morph(app);
  voxrig::cli::register_simulate(app);
  voxrig::cli::register_path(app);
  voxrig::cli::register_centerlines(app);
  voxrig::cli::register_render(app);
  voxrig::cli::register_figure(app);
  voxrig::cli::register_report(app);
  voxrig::cli::register_demo(app);
  voxrig::cli::register_edit(app);
  voxrig::cli::register_blender_addon(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "voxrig: usage error: %s (see 'voxrig --help')\n", e.what());
    return 2;
  } catch (const voxrig::InvalidArgument& e) {
    return fail(2, e.what());
  } catch (const voxrig::InvalidData& e) {
    return fail(3, e.what());
  } catch (const voxrig::IoError& e) {
    return fail(4, e.what());
  } catch (const voxrig::Cancelled& e) {
    return fail(130, "interrupted");
  } catch (const std::bad_alloc&) {
    return fail(3, "out of memory: the volume is too large for this machine");
  } catch (const std::exception& e) {
    return fail(1, e.what());
  }
  return 0;
}

int main(int argc, char** argv) {
  install_stop_handlers();
  start_stop_watchdog();
  const int rc = run_cli(argc, argv);
  g_finished = true;
  return rc;
}
