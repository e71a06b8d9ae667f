#pragma once
// The run log: TickRecords drained from the ring and written as CSV (docs/log-format.md).
//
// Not real-time code: the logger runs in its own thread (realtime runs) or between ticks
// (lockstep runs) and formats with stdio. After open() draining allocates nothing (rows are
// formatted into one reserved buffer; tests/functional/test_noalloc_links.cpp proves it), except
// what an observer does.
#include <atomic>
#include <cstdio>
#include <functional>
#include <string>
#include <thread>

#include "control/cr10_model.hpp"
#include "firmware/control_core.hpp"

namespace cr10::firmware {

//! The CSV header line (no newline), column names with units.
[[nodiscard]] const char* csv_header() noexcept;

//! Formats one record as a CSV line (no newline); TCP positions are computed from the measured
//! and the commanded joints with the model's forward kinematics (tool offset applied).
[[nodiscard]] std::string format_csv_row(const TickRecord& r, const control::Cr10Model& model);
//! As above, into `out` (cleared first); allocates nothing once out has kCsvRowReserve capacity.
void format_csv_row(const TickRecord& r, const control::Cr10Model& model, std::string& out);
//! Capacity that holds any formatted row with its newline [bytes].
inline constexpr std::size_t kCsvRowReserve = 2048;

//! Drains a RecordRing into a CSV file and/or a callback.
class CsvLogger {
 public:
  //! @param ring the core's record ring (this logger is its only consumer).
  CsvLogger(RecordRing& ring, const control::Cr10Model& model);
  ~CsvLogger();
  CsvLogger(const CsvLogger&) = delete;
  CsvLogger& operator=(const CsvLogger&) = delete;

  //! Opens `path` for writing ("-" is stdout) and writes the header. False + message on error.
  [[nodiscard]] bool open(const std::string& path, std::string& error);
  //! Called for every drained record, in order (e.g. to collect the path for a summary).
  void set_observer(std::function<void(const TickRecord&)> observer);

  //! Writes every record now in the ring; returns how many. Call from one thread only.
  std::size_t drain();
  //! Starts a thread that drains every `interval_ms` and flushes; stop() joins it.
  void start_thread(int interval_ms = 20);
  //! Stops the thread (if any), drains what is left, flushes and closes the file.
  void stop();

  //! Rows handed to the file (all drained rows when there is no file) before any error.
  [[nodiscard]] std::uint64_t rows_written() const noexcept { return rows_; }
  //! Rows that could not be written (after the first error nothing more is written).
  [[nodiscard]] std::uint64_t write_errors() const noexcept { return write_errors_; }
  //! The first write error ("" = none), e.g. "write to 'x.csv' failed after 120 rows: No
  //! space left on device". A closed pipe or stdout is a write error (SIGPIPE must be ignored).
  //! Read after stop().
  [[nodiscard]] const std::string& error() const noexcept { return error_; }

 private:
  RecordRing& ring_;
  const control::Cr10Model& model_;
  std::FILE* file_ = nullptr;
  bool owns_file_ = false;
  std::function<void(const TickRecord&)> observer_;
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::uint64_t rows_ = 0;
  std::uint64_t write_errors_ = 0;
  std::string path_;
  std::string error_;
  std::string line_;     //!< the row being written, reserved once (kCsvRowReserve)
  bool failed_ = false;  //!< a write failed: the file is given up, the ring still drained

  //! Records the first failure (errno) and gives the file up.
  void fail(const char* what);
};

}  // namespace cr10::firmware
