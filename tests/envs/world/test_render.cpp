// Tests of envs/world/src/render.cpp, the rendering of the world (docs/design.md#rendering): the image has the
// requested size, objects show their class colours where they are, robots their modality colours,
// shiny objects are hatched, rays, paths and beliefs are drawn, bad sizes are refused.
#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "m2as/core/error.h"
#include "m2as/envs/world/render.h"
#include "test_util.h"

using namespace m2as::envs;
using m2as::testing::error_of;

namespace {

/// Pixels of exactly `colour` (RGB) within `radius` pixels of `at`.
int count_colour(const cv::Mat& img, const cv::Point2d& at, int radius, const Rgb& colour) {
  int n = 0;
  for (int y = static_cast<int>(at.y) - radius; y <= static_cast<int>(at.y) + radius; ++y)
    for (int x = static_cast<int>(at.x) - radius; x <= static_cast<int>(at.x) + radius; ++x) {
      if (x < 0 || y < 0 || x >= img.cols || y >= img.rows) continue;
      const auto& p = img.at<cv::Vec3b>(y, x);
      if (p[2] == colour[0] && p[1] == colour[1] && p[0] == colour[2]) ++n;
    }
  return n;
}

}  // namespace

TEST(Render, ImageHasTheRequestedSize) {
  const World w = make_world(WorldOptions(), 3);
  const cv::Mat img = render_world(w, RenderOptions().width(640).height(480));
  EXPECT_EQ(img.cols, 640);
  EXPECT_EQ(img.rows, 480);
  EXPECT_EQ(img.type(), CV_8UC3);
  // Height from the aspect ratio (a square map: map area square, at least the legend's height).
  const cv::Mat auto_h = render_world(w, RenderOptions().width(900).legend_width(250));
  EXPECT_EQ(auto_h.cols, 900);
  EXPECT_GE(auto_h.rows, 640);
}

TEST(Render, ObjectsShowTheirClassColourAndRobotsTheirModalityColour) {
  const World w = make_world(WorldOptions(), 4);
  const RenderOptions o = RenderOptions().width(900);
  const cv::Mat img = render_world(w, o);
  const RenderTransform t = render_transform(w, o);
  ASSERT_GT(t.scale, 50.0);  // an 8 m map in 650 px
  for (int n = 0; n < w.num_objects(); ++n) {
    const auto& obj = w.objects[n];
    const Rgb c = class_colour(w.classes, obj.class_id);
    EXPECT_GT(count_colour(img, t.to_pixel(obj.position), static_cast<int>(0.5 * obj.size * t.scale), c), 5)
        << "object " << n << " class " << obj.class_id;
  }
  for (int k = 0; k < w.num_robots(); ++k)
    EXPECT_GT(count_colour(img, t.to_pixel(w.robots[k].pose.position), 4, modality_colour(w.robots[k].modality)), 5)
        << "robot " << k;
  // Free space is white, walls dark: the outer wall's corner cell.
  const auto corner = t.to_pixel(w.map.cell_to_world({0, 0}));
  const auto& p = img.at<cv::Vec3b>(static_cast<int>(corner.y), static_cast<int>(corner.x));
  EXPECT_LT(p[0], 80);
}

TEST(Render, ShinyObjectsAreHatchedAndMatteOnesAreNot) {
  World w = make_world(WorldOptions().objects(ObjectOptions().count(4).class_ids({0, 1, 2, 3})), 5);
  const RenderOptions o = RenderOptions().width(900);
  const cv::Mat img = render_world(w, o);
  const RenderTransform t = render_transform(w, o);
  const Rgb white{255, 255, 255};
  for (int n = 0; n < 4; ++n) {
    const int inside = static_cast<int>(0.6 * w.objects[n].size * t.scale);
    const int hatch = count_colour(img, t.to_pixel(w.objects[n].position), inside, white);
    if (w.objects[n].class_id == 3)
      EXPECT_GT(hatch, 10) << "object " << n;
    else
      EXPECT_EQ(hatch, 0) << "object " << n;
  }
}

TEST(Render, RaysPathsLabelsAndBeliefsAreDrawn) {
  const World w = make_world(WorldOptions(), 6);
  const RenderOptions base = RenderOptions().width(900).legend_width(0);
  const cv::Mat plain = render_world(w, base);
  const RenderOptions view = approach_nearest_view(w, base);
  ASSERT_EQ(view.paths().size(), 3u);
  ASSERT_EQ(view.sensor_poses().size(), 3u);
  for (int k = 0; k < 3; ++k) {
    ASSERT_TRUE(view.sensor_poses()[k].has_value()) << "robot " << k;
    EXPECT_GE(view.paths()[k].size(), 2u);
  }
  const cv::Mat drawn = render_world(w, view);
  cv::Mat diff;
  cv::absdiff(plain, drawn, diff);
  EXPECT_GT(cv::countNonZero(diff.reshape(1)), 2000);
  // A belief bar chart in the belief colours beside object 0 (class 1's bar the tallest).
  std::vector<std::vector<double>> beliefs(w.num_objects());
  beliefs[0] = {0.1, 0.7, 0.1, 0.1};
  const cv::Mat with_beliefs = render_world(w, RenderOptions(base).object_probabilities(beliefs));
  const RenderTransform t = render_transform(w, base);
  const auto at = t.to_pixel(w.objects[0].position);
  const int reach =
      static_cast<int>(bounding_radius(w.objects[0], w.classes.shape(w.objects[0].class_id)) * t.scale) + 30;
  EXPECT_GT(count_colour(with_beliefs, at, reach, belief_colour(1)) - count_colour(plain, at, reach, belief_colour(1)),
            20);
  // The belief colours tell the classes apart (the objects' own colours need not: three are red),
  // and the legend shows each beside its class.
  for (int a = 0; a < 10; ++a)
    for (int b = a + 1; b < 10; ++b) {
      const auto ca = belief_colour(a), cb = belief_colour(b);
      int d = 0;
      for (int i = 0; i < 3; ++i) d += std::abs(int(ca[i]) - int(cb[i]));
      EXPECT_GT(d, 60) << "belief colours " << a << " and " << b;
    }
  EXPECT_EQ(belief_colour(10), belief_colour(0));
  const int L = 250;
  const cv::Mat legend_img = render_world(w, RenderOptions(base).legend_width(L).object_probabilities(beliefs));
  const cv::Mat legend = legend_img(cv::Rect(legend_img.cols - L, 0, L, legend_img.rows));
  for (int c = 0; c < w.classes.size(); ++c)
    EXPECT_GT(count_colour(legend, cv::Point2d(L / 2.0, legend.rows / 2.0), std::max(legend.rows, L), belief_colour(c)),
              20)
        << "class " << c << "'s swatch in the legend";
  // Wrong sizes are refused with the option's name.
  beliefs[1] = {0.5, 0.5};
  EXPECT_NE(error_of([&] {
              render_world(w, RenderOptions(base).object_probabilities(beliefs));
            }).find("object_probabilities[1]"),
            std::string::npos);
  EXPECT_NE(error_of([&] { render_world(w, RenderOptions().width(50)); }).find("width"), std::string::npos);
}
