#include "commands.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "stream_connection.hpp"
#include "telerobot/core/increments.hpp"
#include "telerobot/core/operator_model.hpp"

namespace telerobot::ctl {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
using telerobot::Vec3;

namespace {

json read_json_file(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw CtlError("cannot open " + file);
  try {
    return json::parse(in);
  } catch (const std::exception& e) {
    throw CtlError(file + " is not valid JSON: " + e.what());
  }
}

// Takes (or renews) the operator lock for this token's identity. Returns whether it was free
// before, so that a command that took it can give it back.
bool ensure_lock(HttpsClient& c) {
  const json state = json::parse(c.request("GET", "/api/v1/state").body);
  const bool had = state.contains("lock") && !state["lock"]["holder"].is_null();
  c.request("POST", "/api/v1/lock", json::object().dump());
  return !had;
}

void progress_bar(double fraction, const std::string& label) {
  fraction = std::clamp(fraction, 0.0, 1.0);
  const int width = 40;
  const int filled = static_cast<int>(std::lround(fraction * width));
  std::cerr << "\r[" << std::string(filled, '#') << std::string(width - filled, '.') << "] " << std::setw(3)
            << static_cast<int>(std::lround(fraction * 100)) << "% " << label << "   " << std::flush;
}

Vec3 to_point(const json& j) {
  if (!j.is_array() || j.size() != 3) throw CtlError("a waypoint must be [x, y, z]");
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

// The planner's rule (the one POST /api/v1/plans reports), so that the counts streamed live
// are the counts planned: n = max(1, floor(L / increment)) equal increments per leg.
core::Increments split(const std::vector<Vec3>& waypoints, double increment_m) {
  if (waypoints.size() < 2) throw CtlError("a path needs at least 2 waypoints");
  if (!(increment_m > 0.0) || !std::isfinite(increment_m)) throw CtlError("increment must be > 0");
  return core::split_into_increments(waypoints, increment_m);
}

}  // namespace

int cmd_simple(HttpsClient& c, const std::string& method, const std::string& target,
               const std::optional<std::string>& body, bool needs_lock) {
  if (needs_lock) ensure_lock(c);
  const auto a = c.request(method, target, body);
  std::cout << json::parse(a.body).dump(2) << std::endl;
  return 0;
}

int cmd_record(HttpsClient& c, const std::string& id) {
  c.download("/api/v1/motions/" + id + "/record.csv", std::cout);
  std::cout.flush();
  return 0;
}

int cmd_run(HttpsClient& c, const std::string& file, bool dry_run, bool progress) {
  const json request = read_json_file(file);
  if (dry_run) {
    json plan = json::parse(c.request("POST", "/api/v1/plans", request.dump()).body);
    plan.erase("preview");
    std::cout << plan.dump(2) << std::endl;
    return 0;
  }
  const bool took_lock = ensure_lock(c);
  const json created = json::parse(c.request("POST", "/api/v1/motions", request.dump()).body);
  const std::string id = created.at("id").get<std::string>();
  if (progress)
    std::cerr << "motion " << id << " planned: " << created.value("planned_duration_s", 0.0) << " s\n";
  json info;
  for (;;) {
    info = json::parse(c.request("GET", "/api/v1/motions/" + id).body);
    const std::string status = info.value("status", "");
    if (progress) progress_bar(info.value("progress", 0.0), status);
    if (status != "queued" && status != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (progress) std::cerr << '\n';
  if (took_lock) {
    try {
      c.request("DELETE", "/api/v1/lock");
    } catch (const CtlError&) {
    }
  }
  json out = info.contains("summary") ? info["summary"] : info;
  out["id"] = id;
  std::cout << out.dump(2) << std::endl;
  if (info.value("status", "") != "done") {
    std::cerr << "telerobotctl: motion " << id << " ended " << info.value("status", "?") << ": "
              << info.value("message", "") << '\n';
    return 1;
  }
  return 0;
}

int cmd_watch(HttpsClient& c, double rate_hz, double duration_s, bool raw_json) {
  boost::asio::io_context ioc;
  StreamConnection s(ioc, c.tls(), c.url(), c.token());
  boost::asio::steady_timer stop(ioc);
  s.start(
      [&](const json& m) {
        const std::string type = m.value("type", "");
        if (raw_json) {
          std::cout << m.dump() << '\n';
        } else if (type == "telemetry") {
          for (const auto& smp : m["samples"]) {
            std::cout << "cycle=" << smp.value("cycle", 0) << " t=" << smp.value("t", 0.0)
                      << " controller=" << smp.value("controller", "") << " x=" << smp["x"].dump()
                      << " q=" << smp["q"].dump() << '\n';
          }
        } else if (type == "event") {
          std::cout << "event " << m.value("event", "") << ' ' << m.dump() << '\n';
        } else {
          std::cout << type << ' ' << m.dump() << '\n';
        }
        std::cout.flush();
      },
      [&](const std::string& why) {
        std::cerr << "telerobotctl: " << why << '\n';
        stop.cancel();
      });
  s.send({{"type", "subscribe"}, {"rate_hz", rate_hz}});
  if (duration_s > 0) {
    stop.expires_after(
        std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(duration_s)));
    stop.async_wait([&](boost::system::error_code ec) {
      if (!ec) s.close();
    });
  }
  ioc.run();
  return 0;
}

int cmd_increments(HttpsClient& c, const std::string& file, const IncrementOptions& o, bool progress) {
  const json request = read_json_file(file);
  std::vector<Vec3> waypoints;
  for (const auto& w : request.at("waypoints")) waypoints.push_back(to_point(w));
  const double increment = o.increment_m.value_or(request.value("increment", 0.01));
  const double velocity = o.velocity_m_s.value_or(request.value("velocity", 0.02));
  const std::string policy = o.policy.value_or(request.value("policy", "move_and_wait"));
  if (policy != "move_and_wait" && policy != "blend")
    throw CtlError("--policy must be move_and_wait or blend");
  const core::Increments plan = split(waypoints, increment);

  // The probe: one request's round trip (a fresh TLS connection: an over-estimate that the
  // acknowledgements then refine).
  const auto probe_start = Clock::now();
  const json state = json::parse(c.request("GET", "/api/v1/state").body);
  const double probe_rtt = std::chrono::duration<double>(Clock::now() - probe_start).count();
  const Vec3 here = to_point(state.at("x"));
  uint64_t seq = 0;
  if (auto it = state.find("increments"); it != state.end() && it->is_object())
    seq = it->value("last_seq", uint64_t{0});
  const json robot = json::parse(c.request("GET", "/api/v1/robot").body);
  std::size_t queue_limit = 256;
  if (auto b = robot.find("request_bounds"); b != robot.end() && b->is_object())
    queue_limit = std::max<std::size_t>(1, b->value("max_queued_increments", queue_limit));

  // Verified whole before the first increment goes out, as a high-level request is: every
  // waypoint, the limits and the bounds, then the straight approach from where the arm is.
  const bool approach = (here - waypoints.front()).norm() > 1e-4;
  auto verify = [&](const std::vector<Vec3>& points) {
    json check = {{"mode", "low"}, {"increment", increment}, {"velocity", velocity}, {"policy", policy}};
    check["waypoints"] = json::array();
    for (const Vec3& w : points) check["waypoints"].push_back({w[0], w[1], w[2]});
    c.request("POST", "/api/v1/plans", check.dump());
  };
  verify(waypoints);
  if (approach) {
    try {
      verify({here, waypoints.front()});
    } catch (const CtlError& e) {
      throw CtlError("the straight approach from where the arm is to waypoint 1 cannot be made: " +
                         std::string(e.what()),
                     e.status(), e.code());
    }
  }
  const bool took_lock = ensure_lock(c);

  // The approach to the first waypoint goes in increments of the same size, not counted.
  std::vector<Vec3> targets;
  std::size_t approach_count = 0;
  if (approach) {
    targets = split({here, waypoints.front()}, increment).points;
    approach_count = targets.size();
  }
  targets.insert(targets.end(), plan.points.begin(), plan.points.end());
  const uint64_t first_seq = seq + 1, last_seq = seq + targets.size();

  core::OperatorModel::Options mo;
  mo.blend = policy == "blend";
  mo.velocity_m_s = velocity;
  mo.rtt_s = probe_rtt;
  mo.max_in_flight = o.window > 0 ? std::min<std::size_t>(o.window, queue_limit) : queue_limit;
  core::OperatorModel model(here, targets, mo);
  auto seconds = [t0 = Clock::now()] { return std::chrono::duration<double>(Clock::now() - t0).count(); };

  boost::asio::io_context ioc;
  StreamConnection s(ioc, c.tls(), c.url(), c.token());
  uint64_t done_seq = 0;  // highest increment_done
  std::string failure, motion_id;
  Clock::time_point legs_start{}, end{};
  std::size_t max_window = 0;

  auto pump = [&] {
    for (const std::size_t i : model.due(seconds())) {
      if (i >= approach_count && legs_start == Clock::time_point{}) legs_start = Clock::now();
      const Vec3& t = targets[i];
      s.send({{"type", "increment"},
              {"seq", first_seq + i},
              {"position", {t[0], t[1], t[2]}},
              {"velocity", velocity},
              {"policy", policy}});
    }
    max_window = std::max(max_window, model.window());
  };
  auto index_of = [&](const json& m) -> std::optional<std::size_t> {
    if (!m.contains("seq") || !m["seq"].is_number_unsigned()) return std::nullopt;
    const auto q = m["seq"].get<uint64_t>();
    if (q < first_seq || q > last_seq) return std::nullopt;
    return static_cast<std::size_t>(q - first_seq);
  };
  s.start(
      [&](const json& m) {
        const std::string type = m.value("type", "");
        if (type == "error") {
          failure = m["error"].value("message", "the server refused an increment") + " (" +
                    m["error"].value("code", "") + ")";
          s.close();
        } else if (type == "ack") {
          if (const auto i = index_of(m)) model.acknowledged(*i, seconds());
          pump();
        } else if (type == "event") {
          const std::string ev = m.value("event", "");
          if (ev == "increment_done") {
            const auto i = index_of(m);
            if (!i) return;
            if (m.contains("motion_id") && m["motion_id"].is_string())
              motion_id = m["motion_id"].get<std::string>();
            model.finished(*i, seconds());
            done_seq = std::max(done_seq, first_seq + *i);
            if (progress)
              progress_bar(
                  static_cast<double>(model.done()) / static_cast<double>(targets.size()),
                  "increment " + std::to_string(model.done()) + "/" + std::to_string(targets.size()));
            if (model.all_done()) {
              end = Clock::now();
              s.close();
              return;
            }
            pump();
          } else if (ev == "estop" || ev == "fault" || ev == "watchdog" || ev == "stopped") {
            failure = "the controller reported " + ev + ": " + m.value("message", "");
            s.close();
          }
        }
      },
      [&](const std::string& why) {
        if (!model.all_done() && failure.empty()) failure = why;
      });
  s.send({{"type", "subscribe"}, {"rate_hz", 1}});
  s.start_heartbeat(std::chrono::milliseconds(100));
  pump();
  ioc.run();
  if (progress) std::cerr << '\n';
  if (took_lock) {
    try {
      c.request("DELETE", "/api/v1/lock");
    } catch (const CtlError&) {
    }
  }
  if (!failure.empty()) throw CtlError(failure);

  json out{{"mode", "low"},
           {"policy", policy},
           {"increment", increment},
           {"velocity", velocity},
           {"increments", plan.per_leg},
           {"sent", targets.size()},
           {"first_seq", first_seq},
           {"last_seq", last_seq},
           {"rtt_s", model.rtt().smoothed_s()},
           {"max_in_flight", max_window},
           {"completion_time_s", std::chrono::duration<double>(end - legs_start).count()}};
  if (!motion_id.empty()) {
    // The controller closes a live session once the arm has rested a moment; its summary
    // then has the figures measured on the arm.
    out["motion_id"] = motion_id;
    for (int i = 0; i < 50; ++i) {
      const json info = json::parse(c.request("GET", "/api/v1/motions/" + motion_id).body);
      if (info.contains("summary")) {
        out["summary"] = info["summary"];
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }
  std::cout << out.dump(2) << std::endl;
  return 0;
}

}  // namespace telerobot::ctl
