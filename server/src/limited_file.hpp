#pragma once
// A file for Beast's basic_file_body that ends early: serves only the first `limit` bytes
// (the complete rows of a record that is still being written). Streamed in small chunks
// like any file body, never read whole into memory.
#include <boost/beast/core/file.hpp>
#include <cstdint>

namespace telerobot::server {

class LimitedFile {
 public:
  using native_handle_type = boost::beast::file::native_handle_type;

  void set_limit(uint64_t limit) noexcept { limit_ = limit; }
  bool is_open() const { return file_.is_open(); }
  void close(boost::beast::error_code& ec) { file_.close(ec); }
  void open(char const* path, boost::beast::file_mode mode, boost::beast::error_code& ec) {
    file_.open(path, mode, ec);
  }
  std::uint64_t size(boost::beast::error_code& ec) const {
    const std::uint64_t n = file_.size(ec);
    return n < limit_ ? n : limit_;
  }
  std::uint64_t pos(boost::beast::error_code& ec) const { return file_.pos(ec); }
  void seek(std::uint64_t offset, boost::beast::error_code& ec) { file_.seek(offset, ec); }
  std::size_t read(void* buffer, std::size_t n, boost::beast::error_code& ec) const {
    return file_.read(buffer, n, ec);
  }
  std::size_t write(void const* buffer, std::size_t n, boost::beast::error_code& ec) {
    return file_.write(buffer, n, ec);
  }

 private:
  boost::beast::file file_;
  std::uint64_t limit_ = UINT64_MAX;
};

}  // namespace telerobot::server
