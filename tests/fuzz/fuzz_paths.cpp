// The other parsers of client bytes: static file paths (no way out of the web root), the
// Cookie and Authorization headers, and the quoting of client bytes in messages.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>

#include "auth.hpp"
#include "fuzz_server.hpp"
#include "static_files.hpp"
#include "telerobot/error.hpp"

using namespace telerobot;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::filesystem::path root =
      std::filesystem::canonical(std::filesystem::path(TELEROBOT_SOURCE_DIR) / "web");
  static const server::StaticFiles files(root);
  static server::Auth& auth = *[] {
    setenv("TELEROBOT_OPERATOR_TOKEN", fuzz::kOperatorToken, 1);
    setenv("TELEROBOT_OBSERVER_TOKEN", fuzz::kObserverToken, 1);
    return new server::Auth({}, 60.0, 10);
  }();
  const std::string bytes(reinterpret_cast<const char*>(data), size);

  if (auto f = files.resolve(bytes)) {
    const auto rel = f->path.lexically_relative(root);
    fuzz::expect(!rel.empty() && *rel.begin() != "..", "a static file outside the web root",
                 f->path.string());
    fuzz::expect(rel.string().find("node_modules") == std::string::npos ||
                     rel.string().starts_with("node_modules/uplot/") ||
                     rel.string().starts_with("node_modules/three/"),
                 "a file of node_modules other than the vendored packages", f->path.string());
  }
  fuzz::expect(!auth.check_cookie_header(bytes).has_value(), "a made-up cookie is a session", bytes);
  const auto who = auth.check_token(bytes);
  fuzz::expect(!who || bytes == fuzz::kOperatorToken || bytes == fuzz::kObserverToken,
               "a made-up token is valid");

  const std::string quoted = printable(bytes, 64);
  for (unsigned char c : quoted)
    fuzz::expect(c >= 0x20 && c < 0x7f, "printable() let a byte through", quoted);
  fuzz::expect(quoted.size() <= 64 * 4 + 3, "printable() is longer than its bound");
  return 0;
}
