#include "racetick/log/detail/ppm_reader.hpp"

#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "log/log_test_support.hpp"
#include "support/catch.hpp"

using racetick::detail::decode_ppm;

namespace {
std::vector<char> bytes_of(const std::string& header, const std::vector<unsigned char>& rgb) {
  std::vector<char> b(header.begin(), header.end());
  for (unsigned char c : rgb) b.push_back(static_cast<char>(c));
  return b;
}
}  // namespace

TEST_CASE("ppm reader: a P6 with a comment decodes to BGR pixels", "[log]") {
  // 2x1: a red pixel, then a blue one, as RGB triples in the file.
  const cv::Mat img = decode_ppm(bytes_of("P6\n# spooled\n2 1\n255\n", {255, 0, 0, 0, 0, 255}));
  REQUIRE(img.rows == 1);
  REQUIRE(img.cols == 2);
  REQUIRE(img.type() == CV_8UC3);
  CHECK(img.at<cv::Vec3b>(0, 0) == cv::Vec3b(0, 0, 255));  // BGR: red
  CHECK(img.at<cv::Vec3b>(0, 1) == cv::Vec3b(255, 0, 0));  // BGR: blue
}

TEST_CASE("ppm reader: anything but a complete 8-bit P6 is empty", "[log]") {
  CHECK(decode_ppm(bytes_of("P5\n2 1\n255\n", {1, 2})).empty());                // greyscale
  CHECK(decode_ppm(bytes_of("P6\n2 1\n65535\n", {1, 2, 3, 4, 5, 6})).empty());  // 16-bit
  CHECK(decode_ppm(bytes_of("P6\n2 1\n255\n", {1, 2, 3, 4, 5})).empty());       // short data
  CHECK(decode_ppm(bytes_of("P6\n0 1\n255\n", {})).empty());                    // no width
  CHECK(decode_ppm(bytes_of("P6\n2000000 1\n255\n", {1, 2, 3})).empty());       // absurd width
  CHECK(decode_ppm({}).empty());
}

TEST_CASE("ppm reader: reads back what cv::imencode(\".ppm\") wrote, pixel for pixel", "[log]") {
  const racetick::test::NoisyFrame f(64, 36, 5);
  const cv::Mat src(f.height_px, f.width_px, CV_8UC3, const_cast<std::uint8_t*>(f.pixels.data()));
  std::vector<uchar> bytes;
  REQUIRE(cv::imencode(".ppm", src, bytes));
  const auto dir = racetick::test::scratch_dir("ppm_reader");
  REQUIRE(racetick::write_file_atomic(dir, "f.ppm", bytes.data(), bytes.size()));
  const cv::Mat back = racetick::detail::read_ppm(dir / "f.ppm");
  REQUIRE(back.size() == src.size());
  CHECK(cv::norm(back, src, cv::NORM_INF) == 0.0);
  CHECK(racetick::detail::read_ppm(dir / "missing.ppm").empty());
}
