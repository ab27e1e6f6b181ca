// Motion requests and increments through JSON validation and the planner: whatever passes
// validation is planned (bounded in time and memory by RequestBounds), and every plan obeys
// the limits the request was checked against.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_server.hpp"
#include "json_body.hpp"
#include "telerobot/wire/json_io.hpp"

using namespace telerobot;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  auto& srv = fuzz::FuzzServer::instance();
  if (size == 0) return 0;
  const std::string_view text(reinterpret_cast<const char*>(data) + 1, size - 1);
  auto& controller = srv.controller();
  try {
    const auto body = server::parse_json(text, 32);
    if (data[0] & 1) {
      const auto inc = wire::increment_from_json(body, controller.bounds());
      controller.submit_increment(inc);
      controller.step(20);
    } else {
      const auto request = wire::motion_request_from_json(body, controller.robot(), controller.bounds());
      const auto plan = controller.plan(request);
      const double period = controller.robot().control_period_s;
      fuzz::expect(plan.planned_duration_s <= controller.bounds().max_duration_s + 1.0,
                   "a plan longer than the bound");
      fuzz::expect(
          plan.motion.size() <= static_cast<std::size_t>(controller.bounds().max_duration_s / period) + 2,
          "more samples than the bound");
      if (data[0] & 2) {
        controller.start_motion(request);
        controller.step(50);
      }
    }
  } catch (const Error& e) {
    fuzz::expect(e.kind() != ErrorKind::internal, "an internal error", e.what());
    // The message goes into a JSON answer as it is: it must be valid UTF-8 (no raw client byte).
    try {
      (void)nlohmann::json(std::string(e.what())).dump();
    } catch (const nlohmann::json::exception&) {
      fuzz::expect(false, "a message that is not valid UTF-8", e.what());
    }
  }
  srv.settle();
  return 0;
}
