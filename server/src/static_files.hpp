#pragma once
// The browser console's files: `/` → web_root/index.html, `/<path>` → web_root/<path>
// (never node_modules, no dot segments), `/vendor/<pkg>/<rest>` → web_root/node_modules/<pkg>/<rest>
// for the vendored packages only.
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace telerobot::server {

struct StaticFile {
  std::filesystem::path path;
  std::string content_type;
};

class StaticFiles {
 public:
  explicit StaticFiles(std::filesystem::path web_root);
  // nullopt when the path is not allowed or the file does not exist.
  std::optional<StaticFile> resolve(std::string_view url_path) const;
  static std::string content_type_for(const std::filesystem::path& p);

 private:
  std::filesystem::path root_;
};

}  // namespace telerobot::server
