#include "telerobot/control/record.hpp"

#include <cerrno>
#include <cstring>
#include <system_error>

#include "telerobot/error.hpp"

namespace telerobot::control {

RecordWriter::RecordWriter(const std::filesystem::path& file) : path_(file) {
  file_ = std::fopen(file.c_str(), "w");
  if (file_ == nullptr) {
    throw Error(ErrorKind::internal, "record_failed",
                "cannot write the record " + file.string() + ": " + std::strerror(errno));
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 16);
  if (std::fprintf(file_, "%s\n", kHeader) < 0) fail(errno);
  flush();  // the header on disk: a record that fails later keeps it
}

RecordWriter::~RecordWriter() {
  close();
}

void RecordWriter::write(const rt::Measurement& m, double t_s, RecordPhase phase, const Vec3& x_ref,
                         const Vec3& x) {
  if (file_ == nullptr || !error_.empty()) return;
  const int written = std::fprintf(
      file_,
      "%llu,%.3f,%d,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.6f,%.6f,%.6f,%d,%u\n",
      static_cast<unsigned long long>(m.cycle), t_s, static_cast<int>(phase), m.q_ref[0], m.q_ref[1],
      m.q_ref[2], m.q[0], m.q[1], m.q[2], x_ref.x(), x_ref.y(), x_ref.z(), x.x(), x.y(), x.z(), m.u[0],
      m.u[1], m.u[2], static_cast<int>(m.mode), m.flags);
  if (written < 0) fail(errno);
}

void RecordWriter::flush() {
  if (file_ == nullptr || !error_.empty()) return;
  if (std::fflush(file_) != 0) {
    fail(errno);
    return;
  }
  good_bytes_ = std::ftell(file_);
}

void RecordWriter::close() {
  if (file_ == nullptr) return;
  flush();
  // After a failure fclose still tries to write what the buffer holds; whatever it manages
  // is cut off again below, with anything a failed write left half done.
  if (std::fclose(file_) != 0 && error_.empty()) fail(errno);
  file_ = nullptr;
  if (!error_.empty() && good_bytes_ >= 0) {
    std::error_code ec;  // a device (a test's /dev/full) cannot be cut, and needs not be
    std::filesystem::resize_file(path_, static_cast<std::uintmax_t>(good_bytes_), ec);
  }
}

void RecordWriter::fail(int err) {
  error_ = err != 0 ? std::strerror(err) : "write error";
}

}  // namespace telerobot::control
