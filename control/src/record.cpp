#include "telerobot/control/record.hpp"

#include <cerrno>
#include <cstring>

#include "telerobot/error.hpp"

namespace telerobot::control {

RecordWriter::RecordWriter(const std::filesystem::path& file) : path_(file) {
  file_ = std::fopen(file.c_str(), "w");
  if (file_ == nullptr) {
    throw Error(ErrorKind::internal, "record_failed",
                "cannot write the record " + file.string() + ": " + std::strerror(errno));
  }
  std::setvbuf(file_, nullptr, _IOFBF, 1 << 16);
  std::fprintf(file_, "%s\n", kHeader);
}

RecordWriter::~RecordWriter() {
  close();
}

void RecordWriter::write(const rt::Measurement& m, double t_s, RecordPhase phase, const Vec3& x_ref,
                         const Vec3& x) {
  if (file_ == nullptr) return;
  std::fprintf(
      file_,
      "%llu,%.3f,%d,%.9f,%.9f,%.9f,%.9f,%.9f,%.9f,%.7f,%.7f,%.7f,%.7f,%.7f,%.7f,%.6f,%.6f,%.6f,%d,%u\n",
      static_cast<unsigned long long>(m.cycle), t_s, static_cast<int>(phase), m.q_ref[0], m.q_ref[1],
      m.q_ref[2], m.q[0], m.q[1], m.q[2], x_ref.x(), x_ref.y(), x_ref.z(), x.x(), x.y(), x.z(), m.u[0],
      m.u[1], m.u[2], static_cast<int>(m.mode), m.flags);
}

void RecordWriter::flush() {
  if (file_ != nullptr) std::fflush(file_);
}

void RecordWriter::close() {
  if (file_ != nullptr) {
    std::fclose(file_);
    file_ = nullptr;
  }
}

}  // namespace telerobot::control
