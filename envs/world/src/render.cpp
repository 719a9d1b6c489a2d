// Top-down rendering of the world (docs/design.md#rendering), see render.h.
#include "m2as/envs/world/render.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "m2as/core/error.h"

namespace m2as::envs {
namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kFree(255, 255, 255), kOccupied(45, 45, 45), kUnknown(165, 165, 165), kOutside(225, 225, 225);
const cv::Scalar kBlack(0, 0, 0), kWhite(255, 255, 255), kText(30, 30, 30);

cv::Scalar bgr(const Rgb& c) { return cv::Scalar(c[2], c[1], c[0]); }
cv::Point pt(const cv::Point2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
}

void text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.42, const cv::Scalar& colour = kText,
          bool halo = false) {
  if (halo) cv::putText(img, s, at, kFont, scale, kWhite, 3, cv::LINE_AA);
  cv::putText(img, s, at, kFont, scale, colour, 1, cv::LINE_AA);
}

int text_width(const std::string& s, double scale) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
}

/// The corners of an oriented square, in pixels.
std::vector<cv::Point> square_corners(const cv::Point2d& c, double half, double orientation) {
  std::vector<cv::Point> pts;
  const double co = std::cos(orientation), si = std::sin(orientation);
  for (const auto& [u, v] : {std::pair{1.0, 1.0}, {-1.0, 1.0}, {-1.0, -1.0}, {1.0, -1.0}}) {
    // World y is up, image y down: rotate in world terms, then flip y.
    const double wx = half * (co * u - si * v), wy = half * (si * u + co * v);
    pts.push_back(pt({c.x + wx, c.y - wy}));
  }
  return pts;
}

/// A class glyph: filled shape in the class colour, black outline, white hatch when shiny.
void draw_glyph(cv::Mat& img, const cv::Point2d& c, double radius_px, Shape shape, double orientation,
                const Rgb& colour, bool shiny) {
  const double r = std::max(2.0, radius_px);
  const int pad = static_cast<int>(std::ceil(r * 1.5)) + 2;
  const cv::Rect box =
      cv::Rect(pt(c).x - pad, pt(c).y - pad, 2 * pad + 1, 2 * pad + 1) & cv::Rect(0, 0, img.cols, img.rows);
  if (box.empty()) return;
  cv::Mat mask = cv::Mat::zeros(box.size(), CV_8U);
  const cv::Point2d local(c.x - box.x, c.y - box.y);
  std::vector<cv::Point> corners;
  if (shape == Shape::kRound) {
    cv::circle(mask, pt(local), static_cast<int>(std::lround(r)), cv::Scalar(255), cv::FILLED);
  } else {
    corners = square_corners(c, r, orientation);
    std::vector<cv::Point> local_corners;
    for (const auto& p : corners) local_corners.emplace_back(p.x - box.x, p.y - box.y);
    cv::fillConvexPoly(mask, local_corners, cv::Scalar(255));
  }
  cv::Mat roi = img(box);
  roi.setTo(bgr(colour), mask);
  if (shiny) {
    const int period = std::max(4, static_cast<int>(r / 2.5));
    for (int y = 0; y < roi.rows; ++y)
      for (int x = 0; x < roi.cols; ++x)
        if (mask.at<uint8_t>(y, x) && ((x + box.x) - (y + box.y) + 100000 * period) % period < std::max(1, period / 4))
          roi.at<cv::Vec3b>(y, x) = cv::Vec3b(255, 255, 255);
  }
  if (shape == Shape::kRound)
    cv::circle(img, pt(c), static_cast<int>(std::lround(r)), kBlack, 1, cv::LINE_AA);
  else
    cv::polylines(img, corners, true, kBlack, 1, cv::LINE_AA);
}

void draw_robot(cv::Mat& img, const cv::Point2d& c, double heading, double radius_px, const Rgb& colour, bool filled) {
  const int r = static_cast<int>(std::lround(std::max(5.0, radius_px)));
  const cv::Point2d tip(c.x + r * std::cos(heading), c.y - r * std::sin(heading));
  if (filled) {
    cv::circle(img, pt(c), r, bgr(colour), cv::FILLED, cv::LINE_AA);
    cv::circle(img, pt(c), r, kBlack, 1, cv::LINE_AA);
    cv::line(img, pt(c), pt(tip), kWhite, 2, cv::LINE_AA);
  } else {
    cv::circle(img, pt(c), r, bgr(colour), 2, cv::LINE_AA);
    cv::line(img, pt(c), pt(tip), bgr(colour), 2, cv::LINE_AA);
  }
}

void draw_probabilities(cv::Mat& img, cv::Point left_bottom, const std::vector<double>& p,
                        const ClassTable& /*classes*/) {
  const int bar = 6, gap = 1, h = 24;
  const int n = static_cast<int>(p.size());
  const cv::Rect frame(left_bottom.x - 1, left_bottom.y - h - 1, n * (bar + gap) + gap + 1, h + 2);
  cv::rectangle(img, frame, kWhite, cv::FILLED);
  for (int c = 0; c < n; ++c) {
    const double v = std::clamp(std::isfinite(p[c]) ? p[c] : 0.0, 0.0, 1.0);
    const int bh = static_cast<int>(std::lround(v * h));
    const int x = left_bottom.x + gap + c * (bar + gap);
    if (bh > 0) cv::rectangle(img, cv::Rect(x, left_bottom.y - bh, bar, bh), bgr(belief_colour(c)), cv::FILLED);
  }
  cv::rectangle(img, frame, cv::Scalar(90, 90, 90), 1);
}

/// Bounding box (world metres) of what is shown.
void view_bounds(const World& w, const RenderOptions& o, Eigen::Vector2d& lo, Eigen::Vector2d& hi) {
  const GridMap& m = w.map;
  const Eigen::Vector2d map_lo = m.origin();
  const Eigen::Vector2d map_hi = m.origin() + m.resolution() * Eigen::Vector2d(m.width(), m.height());
  if (!o.crop_to_known()) {
    lo = map_lo, hi = map_hi;
    return;
  }
  int x0 = m.width(), y0 = m.height(), x1 = -1, y1 = -1;
  for (int y = 0; y < m.height(); ++y)
    for (int x = 0; x < m.width(); ++x)
      if (m.at(x, y) != CellState::kUnknown)
        x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  if (x1 < 0) {
    lo = map_lo, hi = map_hi;
    return;
  }
  lo = m.origin() + m.resolution() * Eigen::Vector2d(x0, y0);
  hi = m.origin() + m.resolution() * Eigen::Vector2d(x1 + 1, y1 + 1);
  for (const auto& obj : w.objects) lo = lo.cwiseMin(obj.position), hi = hi.cwiseMax(obj.position);
  for (const auto& r : w.robots) lo = lo.cwiseMin(r.pose.position), hi = hi.cwiseMax(r.pose.position);
  lo = (lo.array() - o.margin()).max(map_lo.array());
  hi = (hi.array() + o.margin()).min(map_hi.array());
}

int legend_height(const World& w) { return 64 + 22 * (w.classes.size() + 2) + 22 * 4 + 22 * 4 + 22 * 4 + 50; }

void draw_legend(cv::Mat& img, const World& w, const RenderOptions& o, const RenderTransform& t) {
  const int x0 = img.cols - o.legend_width();
  cv::rectangle(img, cv::Rect(x0, 0, o.legend_width(), img.rows), cv::Scalar(248, 248, 248), cv::FILLED);
  cv::line(img, {x0, 0}, {x0, img.rows}, cv::Scalar(150, 150, 150), 1);
  const int left = x0 + 12, right = img.cols - 8;
  int y = 24;
  auto fit = [&](std::string s, int x, double scale) {
    while (s.size() > 2 && x + text_width(s, scale) > right) s.pop_back();
    return s;
  };
  if (!o.title().empty()) {  // one or two lines
    std::istringstream lines(o.title());
    int shown = 0;
    for (std::string line; std::getline(lines, line) && shown < 2; ++shown) {
      text(img, fit(line, left, 0.5), {left, y}, 0.5, kBlack);
      y += 24;
    }
    y += 2;
  }
  text(img, "objects", {left, y}, 0.45, kBlack);
  y += 20;
  bool any_shiny = false;
  for (int c = 0; c < w.classes.size(); ++c) {
    const bool shiny = w.classes.reflectivity(c) >= o.shiny_threshold();
    any_shiny = any_shiny || shiny;
    draw_glyph(img, {left + 8.0, y - 4.0}, 7.5, w.classes.shape(c), 0.3, class_colour(w.classes, c), shiny);
    if (!o.object_probabilities().empty())  // the class's colour in the belief bars
      cv::rectangle(img, cv::Rect(left + 20, y - 12, 6, 14), bgr(belief_colour(c)), cv::FILLED);
    const int tx = o.object_probabilities().empty() ? left + 22 : left + 32;
    text(img, fit(std::to_string(c) + " " + w.classes.at(c).name, tx, 0.4), {tx, y}, 0.4);
    y += 22;
  }
  if (!o.object_probabilities().empty()) {
    text(img, fit("bars beside a PoI: its class belief,", left, 0.38), {left, y}, 0.38, cv::Scalar(90, 90, 90));
    y += 18;
    text(img, fit("one bar per class, colour as above", left, 0.38), {left, y}, 0.38, cv::Scalar(90, 90, 90));
    y += 22;
  }
  if (!o.object_labels().empty()) {
    text(img, fit("label 3: C L = PoI 3, seen by camera, lidar", left, 0.38), {left, y}, 0.38, cv::Scalar(90, 90, 90));
    y += 18;
    text(img, fit("+0.52 = KL gained this step (nats)", left, 0.38), {left, y}, 0.38, cv::Scalar(90, 90, 90));
    y += 22;
  }
  if (any_shiny) {
    text(img, "hatched: shiny material", {left, y}, 0.38, cv::Scalar(90, 90, 90));
    y += 22;
  }
  y += 6;
  text(img, "robots (sensor rays, paths)", {left, y}, 0.45, kBlack);
  y += 20;
  for (Modality m : kModalities) {
    bool present = false;
    for (const auto& r : w.robots) present = present || r.modality == m;
    if (!present) continue;
    draw_robot(img, {left + 8.0, y - 4.0}, 0.0, 7.0, modality_colour(m), true);
    text(img, modality_name(m), {left + 22, y}, 0.4);
    y += 22;
  }
  y += 6;
  text(img, "map", {left, y}, 0.45, kBlack);
  y += 20;
  for (const auto& [name, colour] : {std::pair{"free", kFree}, {"occupied", kOccupied}, {"unknown", kUnknown}}) {
    cv::rectangle(img, cv::Rect(left + 2, y - 11, 13, 13), colour, cv::FILLED);
    cv::rectangle(img, cv::Rect(left + 2, y - 11, 13, 13), cv::Scalar(120, 120, 120), 1);
    text(img, name, {left + 22, y}, 0.4);
    y += 22;
  }
  // Scale bar: the longest round length that fits.
  double len = 0.0;
  for (double l : {0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0})
    if (l * t.scale <= o.legend_width() - 70) len = l;
  if (len > 0 && y + 20 < img.rows) {
    y += 10;
    const int px = static_cast<int>(std::lround(len * t.scale));
    cv::line(img, {left, y}, {left + px, y}, kBlack, 2);
    cv::line(img, {left, y - 4}, {left, y + 4}, kBlack, 1);
    cv::line(img, {left + px, y - 4}, {left + px, y + 4}, kBlack, 1);
    std::ostringstream s;
    s << len << " m";
    text(img, s.str(), {left + px + 6, y + 4}, 0.4);
  }
}

}  // namespace

Rgb modality_colour(Modality m) {
  switch (m) {
    case Modality::kCamera:
      return {30, 110, 230};
    case Modality::kLidar:
      return {250, 140, 0};
    case Modality::kProximity:
      return {150, 50, 190};
  }
  return {0, 0, 0};
}

Rgb belief_colour(int class_id) {
  static const Rgb kPalette[] = {{31, 119, 180}, {255, 127, 14},  {44, 160, 44},   {214, 39, 40},  {148, 103, 189},
                                 {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
  const int n = static_cast<int>(sizeof kPalette / sizeof kPalette[0]);
  return kPalette[((class_id % n) + n) % n];
}

Rgb class_colour(const ClassTable& classes, int class_id) {
  const Eigen::Vector3d c = classes.rgb(class_id);
  auto to8 = [](double v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0)); };
  return {to8(c[0]), to8(c[1]), to8(c[2])};
}

void RenderOptions::validate(const World& world) const {
  auto fail = [](const std::string& what) { throw Error("render options: " + what); };
  if (width() < 200 || width() > 20000) fail("width: expected 200..20000 pixels, got " + std::to_string(width()));
  if (height() != 0 && (height() < 100 || height() > 20000))
    fail("height: expected 0 (from the aspect ratio) or 100..20000 pixels, got " + std::to_string(height()));
  if (legend_width() < 0 || legend_width() > width() - 100)
    fail("legend_width: expected 0..width - 100 pixels, got " + std::to_string(legend_width()));
  if (!(margin() >= 0.0)) fail("margin: expected a number >= 0");
  if (ray_stride() < 1) fail("ray_stride: expected a positive integer, got " + std::to_string(ray_stride()));
  if (static_cast<int>(sensor_poses().size()) > world.num_robots())
    fail("sensor_poses: " + std::to_string(sensor_poses().size()) + " poses for " + std::to_string(world.num_robots()) +
         " robots");
  if (static_cast<int>(object_labels().size()) > world.num_objects())
    fail("object_labels: " + std::to_string(object_labels().size()) + " labels for " +
         std::to_string(world.num_objects()) + " objects");
  if (static_cast<int>(object_probabilities().size()) > world.num_objects())
    fail("object_probabilities: " + std::to_string(object_probabilities().size()) + " vectors for " +
         std::to_string(world.num_objects()) + " objects");
  for (size_t n = 0; n < object_probabilities().size(); ++n)
    if (!object_probabilities()[n].empty() &&
        static_cast<int>(object_probabilities()[n].size()) != world.classes.size())
      fail("object_probabilities[" + std::to_string(n) + "]: " + std::to_string(object_probabilities()[n].size()) +
           " values for " + std::to_string(world.classes.size()) + " classes");
}

RenderTransform render_transform(const World& world, const RenderOptions& o) {
  RenderTransform t;
  view_bounds(world, o, t.min, t.max);
  const Eigen::Vector2d size = (t.max - t.min).cwiseMax(Eigen::Vector2d::Constant(1e-6));
  const int area_w = o.width() - o.legend_width();
  t.width = o.width();
  if (o.height() > 0) {
    t.height = o.height();
    t.scale = std::min(area_w / size.x(), t.height / size.y());
  } else {
    t.scale = area_w / size.x();
    t.height = static_cast<int>(std::ceil(size.y() * t.scale));
    if (o.legend_width() > 0) t.height = std::max(t.height, legend_height(world));
    t.height = std::clamp(t.height, 100, 20000);
    t.scale = std::min(t.scale, t.height / size.y());
  }
  t.x0 = 0.5 * (area_w - size.x() * t.scale);
  t.y0 = 0.5 * (t.height - size.y() * t.scale);
  return t;
}

cv::Mat render_world(const World& w, const RenderOptions& o) {
  o.validate(w);
  const RenderTransform t = render_transform(w, o);
  const int area_w = o.width() - o.legend_width();
  cv::Mat img(t.height, t.width, CV_8UC3, kOutside);

  // Map: every pixel of the map area looks up its cell.
  const GridMap& m = w.map;
  const auto shade = [](const cv::Scalar& s) { return cv::Vec3b(s[0], s[1], s[2]); };
  const cv::Vec3b free = shade(kFree), occupied = shade(kOccupied), unknown = shade(kUnknown);
  for (int py = 0; py < t.height; ++py) {
    auto* row = img.ptr<cv::Vec3b>(py);
    const double wy = t.max.y() - (py + 0.5 - t.y0) / t.scale;
    for (int px = 0; px < area_w; ++px) {
      const double wx = t.min.x() + (px + 0.5 - t.x0) / t.scale;
      if (wx < t.min.x() || wx > t.max.x() || wy < t.min.y() || wy > t.max.y()) continue;
      const Cell c = m.world_to_cell({wx, wy});
      if (!m.contains(c)) continue;
      const CellState s = m.at(c);
      row[px] = s == CellState::kFree ? free : s == CellState::kOccupied ? occupied : unknown;
    }
  }
  cv::Mat view = img(cv::Rect(0, 0, area_w, t.height));

  // Paths.
  for (size_t i = 0; i < o.paths().size(); ++i) {
    const auto& path = o.paths()[i];
    if (path.empty()) continue;
    Rgb colour{90, 90, 90};
    if (i < o.path_colours().size())
      colour = o.path_colours()[i];
    else if (static_cast<int>(i) < w.num_robots())
      colour = modality_colour(w.robots[i].modality);
    std::vector<cv::Point> pts;
    for (const auto& p : path) pts.push_back(pt(t.to_pixel(p)));
    cv::polylines(view, pts, false, bgr(colour), 2, cv::LINE_AA);
    cv::circle(view, pts.back(), 3, bgr(colour), cv::FILLED, cv::LINE_AA);
  }

  // Objects.
  for (const Object& obj : w.objects)
    draw_glyph(view, t.to_pixel(obj.position), obj.size * t.scale, w.classes.shape(obj.class_id), obj.orientation,
               class_colour(w.classes, obj.class_id), w.classes.reflectivity(obj.class_id) >= o.shiny_threshold());

  // Sensor rays, blended so the map shows through.
  if (!o.sensor_poses().empty()) {
    cv::Mat overlay = view.clone();
    for (size_t k = 0; k < o.sensor_poses().size(); ++k) {
      if (!o.sensor_poses()[k]) continue;
      const Pose2& pose = *o.sensor_poses()[k];
      const Modality mod = w.robots[k].modality;
      const auto angles = beam_angles(w.sensors, mod);
      const auto hits = cast_beams(w.sensors, mod, w.scene(), pose);
      const cv::Scalar colour = bgr(modality_colour(mod));
      for (size_t b = 0; b < hits.size(); b += static_cast<size_t>(o.ray_stride())) {
        const Eigen::Vector2d end = pose.position + hits[b].distance * direction(pose.heading + angles[b]);
        cv::line(overlay, pt(t.to_pixel(pose.position)), pt(t.to_pixel(end)), colour, 1, cv::LINE_AA);
        if (hits[b].kind != HitKind::kNone) cv::circle(overlay, pt(t.to_pixel(end)), 2, colour, cv::FILLED);
      }
    }
    cv::addWeighted(overlay, 0.65, view, 0.35, 0.0, view);
  }

  // Per-object labels and beliefs, above the rays.
  for (int n = 0; n < w.num_objects(); ++n) {
    const Object& obj = w.objects[n];
    const cv::Point2d c = t.to_pixel(obj.position);
    const double r = bounding_radius(obj, w.classes.shape(obj.class_id)) * t.scale;
    if (n < static_cast<int>(o.object_labels().size()) && !o.object_labels()[n].empty()) {
      const std::string& s = o.object_labels()[n];
      text(view, s, pt({c.x - 0.5 * text_width(s, 0.4), c.y - r - 5}), 0.4, kBlack, true);
    }
    if (n < static_cast<int>(o.object_probabilities().size()) && !o.object_probabilities()[n].empty())
      draw_probabilities(view, pt({c.x + r + 4, c.y + 12}), o.object_probabilities()[n], w.classes);
  }

  // Robots (and a hollow marker where each senses from).
  for (int k = 0; k < w.num_robots(); ++k) {
    const Rgb colour = modality_colour(w.robots[k].modality);
    const double r = w.robot_radius * t.scale;
    if (k < static_cast<int>(o.sensor_poses().size()) && o.sensor_poses()[k]) {
      const Pose2& p = *o.sensor_poses()[k];
      draw_robot(view, t.to_pixel(p.position), p.heading, r, colour, false);
    }
    const Pose2& p = w.robots[k].pose;
    const cv::Point2d c = t.to_pixel(p.position);
    draw_robot(view, c, p.heading, r, colour, true);
    text(view, std::to_string(k), pt({c.x + std::max(5.0, r) + 2, c.y + std::max(5.0, r) + 8}), 0.38, kBlack, true);
  }

  if (o.legend_width() > 0) draw_legend(img, w, o, t);
  return img;
}

RenderOptions approach_nearest_view(const World& w, RenderOptions o) {
  std::vector<std::optional<Pose2>> poses(w.num_robots());
  std::vector<std::vector<Eigen::Vector2d>> paths(w.num_robots());
  for (int k = 0; k < w.num_robots(); ++k) {
    const Eigen::Vector2d from = w.robots[k].pose.position;
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (int n = 0; n < w.num_objects(); ++n) {
      const auto d = path_distance(w, from, n);
      if (d && *d < best_d) best = n, best_d = *d;
    }
    if (best < 0) continue;
    paths[k] = path_to_object(w, from, best);
    paths[k].front() = from;
    poses[k] = observation_pose(w, best, paths[k].back());
    paths[k].push_back(poses[k]->position);
  }
  std::vector<std::string> labels;
  for (int n = 0; n < w.num_objects(); ++n) labels.push_back(std::to_string(n));
  return o.sensor_poses(poses).paths(paths).object_labels(labels);
}

}  // namespace m2as::envs
