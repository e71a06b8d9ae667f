#include <catch2/catch.hpp>

#include <sys/mman.h>

#include <string>
#include <thread>

#include "platform/realtime.hpp"

using cr10::platform::RealtimeReport;
using cr10::platform::RealtimeRequest;

TEST_CASE("enter_realtime reports what it obtained without aborting", "[platform][realtime]") {
  RealtimeRequest request;
  request.priority = 1;  // lowest FIFO priority: harmless on a shared machine if it is granted
  request.cpu = 0;
  request.stack_prefault_bytes = 256 * 1024;
  request.heap_reserve_bytes = 1024 * 1024;
  RealtimeReport report;
  // On a separate thread, so the test runner keeps its normal scheduling and affinity.
  std::thread worker([&]() { report = cr10::platform::enter_realtime(request); });
  worker.join();
  ::munlockall();  // undo the process-wide MCL_FUTURE for the rest of the suite

  INFO(report.summary());
  INFO(report.messages);
  WARN("real-time setup: " + report.summary() + (report.messages.empty() ? "" : "\n") +
       report.messages);
  CHECK(report.requested.priority == 1);
  CHECK_FALSE(report.summary().empty());
  // Each requested step either succeeded or says why not.
  if (!report.all_ok()) {
    CHECK_FALSE(report.messages.empty());
  }
  if (report.sched_fifo) {
    CHECK(report.priority_got == 1);
  }
  if (report.affinity_set) {
    CHECK(report.cpu == 0);
  }
}

TEST_CASE("enter_realtime with nothing requested succeeds trivially", "[platform][realtime]") {
  RealtimeRequest request;
  request.priority = 0;
  request.cpu = -1;
  request.lock_memory = false;
  request.stack_prefault_bytes = 0;
  request.heap_reserve_bytes = 0;
  request.tune_malloc = false;
  const RealtimeReport report = cr10::platform::enter_realtime(request);
  CHECK(report.all_ok());
  CHECK(report.messages.empty());
  CHECK_FALSE(report.sched_fifo);
}

TEST_CASE("enter_realtime clips a stack pre-fault larger than the thread stack",
          "[platform][realtime]") {
  RealtimeRequest request;
  request.priority = 0;
  request.lock_memory = false;
  request.heap_reserve_bytes = 0;
  request.tune_malloc = false;
  request.stack_prefault_bytes = 64ULL * 1024 * 1024 * 1024;  // far beyond any thread stack
  RealtimeReport report;
  std::thread worker([&]() { report = cr10::platform::enter_realtime(request); });
  worker.join();
  CHECK_FALSE(report.stack_prefaulted);
  CHECK_FALSE(report.all_ok());
  CHECK(report.messages.find("stack") != std::string::npos);
}

TEST_CASE("preflight probe and kernel model describe the machine", "[platform][realtime]") {
  const auto caps = cr10::platform::probe_realtime();
  const std::string model = cr10::platform::kernel_preemption_model();
  WARN(caps.describe());
  CHECK(model.find("uname -v:") != std::string::npos);
  CHECK(caps.online_cpus >= 1);
  CHECK(caps.fifo_priority_max >= caps.fifo_priority_min);
  if (caps.sched_fifo_possible) {
    CHECK(caps.sched_fifo_max >= caps.fifo_priority_min);
  }
  CHECK(caps.preemption == model);
}
