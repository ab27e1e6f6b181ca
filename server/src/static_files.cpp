#include "static_files.hpp"

#include <array>
#include <vector>

namespace telerobot::server {
namespace {

constexpr std::array<std::string_view, 3> kVendored = {"uplot", "three", "mqtt"};  // mqtt: fleet.html

// Splits into segments, refusing anything that could step outside the tree or reach a
// hidden file: empty, "." or ".." segments, leading dots, backslashes, NUL, percent escapes.
std::optional<std::vector<std::string>> segments(std::string_view path) {
  std::vector<std::string> out;
  if (path.empty() || path.front() != '/') return std::nullopt;
  std::size_t pos = 1;
  while (pos <= path.size()) {
    std::size_t end = path.find('/', pos);
    if (end == std::string_view::npos) end = path.size();
    std::string_view seg = path.substr(pos, end - pos);
    if (seg.empty() || seg.front() == '.') return std::nullopt;
    if (seg.find_first_of(std::string_view("\\%\0:", 4)) != std::string_view::npos) return std::nullopt;
    out.emplace_back(seg);
    pos = end + 1;
  }
  return out;
}

bool within(const std::filesystem::path& p, const std::filesystem::path& base) {
  auto rel = p.lexically_relative(base);
  return !rel.empty() && *rel.begin() != "..";
}

}  // namespace

StaticFiles::StaticFiles(std::filesystem::path web_root) {
  std::error_code ec;
  root_ = std::filesystem::weakly_canonical(web_root, ec);
  if (ec) root_ = web_root;
}

std::optional<StaticFile> StaticFiles::resolve(std::string_view url_path) const {
  if (url_path == "/") url_path = "/index.html";
  auto segs = segments(url_path);
  if (!segs || segs->empty()) return std::nullopt;
  std::filesystem::path base = root_;
  std::size_t first = 0;
  if ((*segs)[0] == "node_modules") return std::nullopt;
  if ((*segs)[0] == "vendor") {
    if (segs->size() < 3) return std::nullopt;
    bool known = false;
    for (auto v : kVendored) known = known || (*segs)[1] == v;
    if (!known) return std::nullopt;
    base = root_ / "node_modules" / (*segs)[1];
    first = 2;
  }
  std::filesystem::path p = base;
  for (std::size_t i = first; i < segs->size(); ++i) p /= (*segs)[i];
  std::error_code ec;
  // Symlinks must not lead out of the allowed tree either.
  auto real = std::filesystem::canonical(p, ec);
  if (ec || !std::filesystem::is_regular_file(real, ec)) return std::nullopt;
  auto real_base = std::filesystem::canonical(base, ec);
  if (ec || !within(real, real_base)) return std::nullopt;
  if (first == 0) {
    for (const auto& part : real.lexically_relative(real_base))
      if (part == "node_modules") return std::nullopt;
  }
  return StaticFile{real, content_type_for(real)};
}

std::string StaticFiles::content_type_for(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".txt" || ext == ".md") return "text/plain; charset=utf-8";
  if (ext == ".csv") return "text/csv; charset=utf-8";
  if (ext == ".woff2") return "font/woff2";
  if (ext == ".wasm") return "application/wasm";
  return "application/octet-stream";
}

}  // namespace telerobot::server
