// The built-in guidances (include/dfp/guidance.h), written from their
// definitions in docs/guidance.md, and the parser of their text form.
#include <dfp/guidance.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <dfp/error.h>
#include "model/values.h"

namespace dfp {

namespace {

// The ego's speed |(vx, vy)| from ego_current_state, or a named error.
double ego_speed(const GuidanceStep& s, const char* who) {
  if (!s.ego_current_state)
    throw Error(std::string("guidance '") + who +
                "': the scene has no ego_current_state (features 4, 5: vx, vy, m/s, give the ego's speed; a Flow "
                "Planner scene must carry it too)");
  return std::hypot(double(s.ego_current_state[4]), double(s.ego_current_state[5]));
}

void check_range(const char* who, const char* what, double v, double lo, bool lo_open, double hi, const char* unit) {
  if (!(lo_open ? v > lo : v >= lo) || !(v <= hi))
    throw Error(std::string("guidance '") + who + "': " + what + " = " + value_text(v) + ": expected " + value_text(lo) +
                (lo_open ? " < " : " <= ") + what + " <= " + value_text(hi) + " (" + unit + ")");
}

// Whether `key` is one of the comma-separated names in `takes`.
bool takes_key(const char* takes, const std::string& key) {
  std::string_view t(takes);
  while (!t.empty()) {
    const std::size_t comma = t.find(',');
    if (t.substr(0, comma) == key) return true;
    if (comma == std::string_view::npos) break;
    t = t.substr(comma + 2);  // ", "
  }
  return false;
}

}  // namespace

// ---- stop ------------------------------------------------------------------

StopGuidance::StopGuidance(double decel, bool guide_last) : decel_(decel), last_(guide_last) {
  check_range("stop", "decel", decel, 0, true, 20, "m/s^2");
}

bool StopGuidance::guide(const GuidanceStep& s, float* delta) {
  const double v = ego_speed(s, "stop");
  const double limit = v * v / (2 * decel_);
  const float* p = s.trajectory;
  // The first point farther than the limit from the ego (the origin).
  const double limit2 = limit * limit;
  int k = 0;
  for (; k < s.points; ++k) {
    const double x = p[4 * k], y = p[4 * k + 1];
    if (x * x + y * y > limit2) break;
  }
  if (k == s.points) return false;
  // Where the path from the point before it (the ego for k = 0) crosses the
  // circle of radius `limit`: a + u e with |a + u e| = limit, u in [0, 1].
  const double ax = k > 0 ? p[4 * (k - 1)] : 0.0, ay = k > 0 ? p[4 * (k - 1) + 1] : 0.0;
  const double ex = p[4 * k] - ax, ey = p[4 * k + 1] - ay;
  const double qa = ex * ex + ey * ey, qb = 2 * (ax * ex + ay * ey), qc = ax * ax + ay * ay - limit * limit;
  const double u = qa > 0 ? std::clamp((-qb + std::sqrt(std::max(0.0, qb * qb - 4 * qa * qc))) / (2 * qa), 0.0, 1.0)
                          : 0.0;
  const double qx = ax + u * ex, qy = ay + u * ey;
  // It and every later point go there.
  for (int j = k; j < s.points; ++j) {
    delta[4 * j] = float(qx - double(p[4 * j]));
    delta[4 * j + 1] = float(qy - double(p[4 * j + 1]));
  }
  return true;
}

// ---- centerline ------------------------------------------------------------

CenterlineGuidance::CenterlineGuidance(double weight, bool guide_last) : weight_(weight), last_(guide_last) {
  check_range("centerline", "weight", weight, 0, true, 1, "the fraction of the lateral offset removed per evaluation");
}

bool CenterlineGuidance::guide(const GuidanceStep& s, float* delta) {
  if (!s.route_lanes || s.route_num <= 0 || s.route_len < 2) return false;
  constexpr int kF = 12;  // features per route point (docs/scene.md)
  constexpr int kSeg = 10;  // per segment: ax, ay, ex, ey, |e|^2, |e|, its box: x min, x max, y min, y max
  auto valid = [](const float* f) {
    for (int i = 0; i < 8; ++i)
      if (f[i] != 0.0f) return true;
    return false;
  };
  auto lane_of = [&](int i) { return s.route_lanes + std::size_t(i) * s.route_len * kF; };
  // Each lane's run of valid points from point 0 (route lanes fill from
  // point 0; a padded lane has none), its bounding box and its segments:
  // once per plan (the route is the encoded scene's, the same at every
  // evaluation). lanes_: [route_num][5] (points, x min, x max, y min, y max),
  // whether there is a route, then [route_num][route_len - 1][kSeg].
  const std::size_t flag = std::size_t(s.route_num) * 5, segs = flag + 1;
  const std::size_t per_lane = std::size_t(s.route_len - 1) * kSeg;
  const std::size_t size = segs + std::size_t(s.route_num) * per_lane;
  if (lanes_.size() < size) lanes_.resize(size);
  if (s.call == 0 || s.route_lanes != route_seen_) {
    route_seen_ = s.route_lanes;
    bool any_lane = false;
    for (int i = 0; i < s.route_num; ++i) {
      const float* lane = lane_of(i);
      double* b = &lanes_[std::size_t(i) * 5];
      int n = 0;
      b[1] = b[3] = std::numeric_limits<double>::infinity(), b[2] = b[4] = -b[1];
      for (; n < s.route_len && valid(lane + n * kF); ++n) {
        const double x = lane[n * kF], y = lane[n * kF + 1];
        b[1] = std::min(b[1], x), b[2] = std::max(b[2], x), b[3] = std::min(b[3], y), b[4] = std::max(b[4], y);
      }
      b[0] = n;
      any_lane = any_lane || n >= 2;
      double* g = &lanes_[segs + std::size_t(i) * per_lane];
      for (int j = 0; j + 1 < n; ++j, g += kSeg) {
        g[0] = lane[j * kF], g[1] = lane[j * kF + 1];
        g[2] = lane[(j + 1) * kF] - g[0], g[3] = lane[(j + 1) * kF + 1] - g[1];
        g[4] = g[2] * g[2] + g[3] * g[3];
        g[5] = std::sqrt(g[4]);
        g[6] = std::min(g[0], g[0] + g[2]), g[7] = std::max(g[0], g[0] + g[2]);
        g[8] = std::min(g[1], g[1] + g[3]), g[9] = std::max(g[1], g[1] + g[3]);
      }
    }
    lanes_[flag] = any_lane;
  }
  const bool route = lanes_[flag] != 0;
  if (!route) return false;
  const float* p = s.trajectory;
  bool any = false;
  // Per point, the lanes in order of the distance to their bounding box
  // (then of their index), so that the search stops at the first lane whose
  // box is farther than the nearest segment found: each next lane is picked
  // from the rest as the search goes, so a point near one lane costs one
  // pass over the boxes, not a sort (order_ and box_d2_ grow once: no
  // allocation after).
  if (order_.size() < std::size_t(s.route_num)) order_.resize(std::size_t(s.route_num)), box_d2_.resize(order_.size());
  for (int k = 0; k < s.points; ++k) {
    const double x = p[4 * k], y = p[4 * k + 1];
    double best = std::numeric_limits<double>::infinity(), qx = 0, qy = 0, dx = 0, dy = 0;
    int lanes = 0;
    for (int i = 0; i < s.route_num; ++i) {
      const double* b = &lanes_[std::size_t(i) * 5];
      if (b[0] < 2) continue;
      const double bx = std::max({b[1] - x, 0.0, x - b[2]}), by = std::max({b[3] - y, 0.0, y - b[4]});
      box_d2_[std::size_t(lanes)] = bx * bx + by * by, order_[std::size_t(lanes)] = i;
      ++lanes;
    }
    for (int r = 0; r < lanes; ++r) {
      // The nearest remaining box (the lowest index on a tie) to slot r.
      int m = r;
      for (int q = r + 1; q < lanes; ++q)
        if (box_d2_[std::size_t(q)] < box_d2_[std::size_t(m)] ||
            (box_d2_[std::size_t(q)] == box_d2_[std::size_t(m)] && order_[std::size_t(q)] < order_[std::size_t(m)]))
          m = q;
      std::swap(box_d2_[std::size_t(r)], box_d2_[std::size_t(m)]);
      std::swap(order_[std::size_t(r)], order_[std::size_t(m)]);
      if (!(box_d2_[std::size_t(r)] < best)) break;
      const int i = order_[std::size_t(r)];
      const int n = int(lanes_[std::size_t(i) * 5]);
      const double* g = &lanes_[segs + std::size_t(i) * per_lane];
      for (int j = 0; j + 1 < n; ++j, g += kSeg) {
        // A segment whose box is farther than the nearest point found cannot
        // be nearer: skipped (the margin, 1e-6 relative and 1e-12 m^2, is
        // far above the rounding of d2 below, so the same segment wins as
        // when every one is computed).
        const double sx = std::max({g[6] - x, 0.0, x - g[7]}), sy = std::max({g[8] - y, 0.0, y - g[9]});
        if (sx * sx + sy * sy > best * (1 + 1e-6) + 1e-12) continue;
        const double ax = g[0], ay = g[1], ex = g[2], ey = g[3], len2 = g[4];
        if (len2 <= 0) continue;
        const double u = std::clamp(((x - ax) * ex + (y - ay) * ey) / len2, 0.0, 1.0);
        const double cx = ax + u * ex, cy = ay + u * ey;
        const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        if (d2 < best) best = d2, qx = cx, qy = cy, dx = ex / g[5], dy = ey / g[5];
      }
    }
    // The lateral part of the offset to the nearest centre-line point (the
    // part across the segment's direction): never along the lane.
    const double ox = qx - x, oy = qy - y, along = ox * dx + oy * dy;
    const double lx = ox - along * dx, ly = oy - along * dy;
    if (lx == 0 && ly == 0) continue;
    delta[4 * k] = float(weight_ * lx);
    delta[4 * k + 1] = float(weight_ * ly);
    any = true;
  }
  return any;
}

// ---- start -----------------------------------------------------------------

StartGuidance::StartGuidance(double distance, double standstill, bool guide_last)
    : distance_(distance), standstill_(standstill), last_(guide_last) {
  check_range("start", "distance", distance, 0, true, 200, "m");
  check_range("start", "standstill", standstill, 0, false, 5, "m/s");
}

bool StartGuidance::guide(const GuidanceStep& s, float* delta) {
  if (ego_speed(s, "start") > standstill_ || s.points <= 0) return false;
  const double last_x = s.trajectory[4 * (s.points - 1)];
  if (last_x >= distance_) return false;
  const double shortfall = distance_ - last_x;
  for (int k = 0; k < s.points; ++k) delta[4 * k] = float(shortfall * double(k + 1) / double(s.points));
  return true;
}

// ---- the text form ---------------------------------------------------------

std::unique_ptr<Guidance> make_guidance(std::string_view spec) {
  const std::size_t colon = spec.find(':');
  const std::string name(spec.substr(0, colon));
  const char* known = "stop, centerline or start";
  if (name != "stop" && name != "centerline" && name != "start")
    throw Error("guidance '" + name + "': unknown guidance (expected " + known + ", as name:key=value,...)");
  const char* takes = name == "stop" ? "decel, last" : name == "centerline" ? "weight, last" : "distance, standstill, last";
  struct Param {
    std::string key;
    double value;
  };
  std::vector<Param> params;
  if (colon != std::string_view::npos) {
    std::string_view rest = spec.substr(colon + 1);
    while (true) {
      const std::size_t comma = rest.find(',');
      const std::string_view item = rest.substr(0, comma);
      const std::size_t eq = item.find('=');
      if (eq == std::string_view::npos || eq == 0)
        throw Error("guidance '" + name + "': '" + std::string(item) + "' is not key=value (" + name + " takes " +
                    takes + ")");
      const std::string key(item.substr(0, eq));
      const std::string_view text = item.substr(eq + 1);
      if (!takes_key(takes, key))
        throw Error("guidance '" + name + "': unknown parameter '" + key + "' (" + name + " takes " + takes + ")");
      for (const Param& q : params)
        if (q.key == key) throw Error("guidance '" + name + "': parameter '" + key + "' given twice");
      double v = 0;
      const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
      if (text.empty() || ec != std::errc() || ptr != text.data() + text.size())
        throw Error("guidance '" + name + "': " + key + " = '" + std::string(text) + "' is not a number");
      params.push_back({key, v});
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
    }
  }
  auto get = [&](const char* key, const char* what) -> double {
    for (const Param& q : params)
      if (q.key == key) return q.value;
    throw Error("guidance '" + name + "': missing parameter '" + key + "' (" + what + ")");
  };
  auto get_or = [&](const char* key, double dflt) {
    for (const Param& q : params)
      if (q.key == key) return q.value;
    return dflt;
  };
  const double last = get_or("last", 1);
  if (last != 0 && last != 1)
    throw Error("guidance '" + name + "': last = " + value_text(last) + ": expected 0 or 1 (guide the last evaluation)");
  if (name == "stop") return std::make_unique<StopGuidance>(get("decel", "the deceleration in m/s^2, 0 < decel <= 20"), last == 1);
  if (name == "centerline")
    return std::make_unique<CenterlineGuidance>(get("weight", "0 < weight <= 1"), last == 1);
  return std::make_unique<StartGuidance>(get("distance", "the minimum progress in m, 0 < distance <= 200"),
                                         get_or("standstill", 0.5), last == 1);
}

}  // namespace dfp
