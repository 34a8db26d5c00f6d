// gate_dataset: writes a labelled gate dataset in the Ultralytics YOLO pose layout from frames the
// renderer draws at seeded random poses around and along tracks (the shipped ones, or random held-out
// tracks), in both looks, most of them domain-randomised (sim/domain_randomisation.hpp):
//   OUT/images/SPLIT/NNNNNN.{png,jpg}, OUT/labels/SPLIT/NNNNNN.txt (one line per gate:
//   `0 cx cy w h` + TL TR BR BL `x y v`, normalised; v = 2 visible, 1 occluded, 0 out of the image),
//   OUT/truth_SPLIT.jsonl (per frame: track, look, randomised, the lens (distortion, when drawn), gates
//   with id, fully_visible, opening width and the corners in pixels), OUT/data.yaml.
// Reproducible: the same arguments write the same files.
//
//   gate_dataset --out DIR [--split train|val|test] [--frames N] [--seed S]
//                [--tracks shipped|random|NAME,...] [--random-tracks N] [--randomised P] [--vq2 P]
//                [--format png|jpg] [--chunk N] [--first INDEX]   (file numbers start at INDEX)
//                [--rolled P] [--max-roll-deg D]   (racing attitudes: P of the poses rolled by up to
//                                                   +-D deg more; default 0.35 and 100)
//                [--distorted P]   (lens distortion: P of the chunks through a random lens,
//                                   sim/lens_distortion.hpp; default 0, the shipped model's data)
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "racetick/sim/gate_dataset.hpp"
#include "racetick/sim/lens_distortion.hpp"
#include "racetick/sim/renderer.hpp"

namespace {

namespace fs = std::filesystem;
using namespace racetick;

struct Args {
  std::string out, split = "train", tracks = "shipped", format = "jpg";
  int frames = 1000, random_tracks = 12, chunk = 40, first = 0;
  std::uint64_t seed = 1;
  double randomised = 0.75, vq2 = 0.6;
  // Racing attitudes (sim::RacingRoll): a third of the poses banked up to 100 deg, as in a turn.
  double rolled = 0.35, max_roll_deg = 100.0;
  // Lens distortion (sim::random_lens_distortion): off by default, so the model card's command still
  // writes the shipped model's data draw for draw (the lens has its own random stream).
  double distorted = 0.0;
};

[[noreturn]] void usage(const std::string& why) {
  std::cerr << "gate_dataset: " << why << "\n"
            << "usage: gate_dataset --out DIR [--split train|val|test] [--frames N] [--seed S]\n"
            << "                    [--tracks shipped|random|NAME,...] [--random-tracks N] [--randomised P]\n"
            << "                    [--vq2 P] [--format png|jpg] [--chunk N] [--first INDEX]\n"
            << "                    [--rolled P] [--max-roll-deg D] [--distorted P]\n";
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(s + " needs a value");
      return argv[++i];
    };
    if (s == "--out")
      a.out = value();
    else if (s == "--split")
      a.split = value();
    else if (s == "--frames")
      a.frames = std::stoi(value());
    else if (s == "--seed")
      a.seed = std::stoull(value());
    else if (s == "--tracks")
      a.tracks = value();
    else if (s == "--random-tracks")
      a.random_tracks = std::stoi(value());
    else if (s == "--randomised")
      a.randomised = std::stod(value());
    else if (s == "--vq2")
      a.vq2 = std::stod(value());
    else if (s == "--format")
      a.format = value();
    else if (s == "--first")
      a.first = std::stoi(value());
    else if (s == "--rolled")
      a.rolled = std::stod(value());
    else if (s == "--max-roll-deg")
      a.max_roll_deg = std::stod(value());
    else if (s == "--distorted")
      a.distorted = std::stod(value());
    else if (s == "--chunk")
      a.chunk = std::max(1, std::stoi(value()));
    else if (s == "-h" || s == "--help")
      usage("help");
    else
      usage("unknown option " + s);
  }
  if (a.out.empty()) usage("--out is required");
  if (!(a.rolled >= 0.0 && a.rolled <= 1.0)) usage("--rolled must be a probability in [0, 1]");
  if (!(a.distorted >= 0.0 && a.distorted <= 1.0)) usage("--distorted must be a probability in [0, 1]");
  if (!(a.max_roll_deg >= 0.0 && a.max_roll_deg <= 180.0)) usage("--max-roll-deg must be in [0, 180]");
  if (a.format != "png" && a.format != "jpg") usage("--format must be png or jpg");
  return a;
}

std::vector<sim::Track> tracks_for(const Args& a) {
  std::vector<sim::Track> out;
  if (a.tracks == "random") {
    for (int k = 0; k < a.random_tracks; ++k)
      out.push_back(sim::random_track(sim::hash_words(a.seed, static_cast<std::uint64_t>(k), 0x72ull)));
    return out;
  }
  const std::string list = a.tracks == "shipped" ? "circuit,height_turns,split_s" : a.tracks;
  std::stringstream ss(list);
  for (std::string name; std::getline(ss, name, ',');) {
    const std::string p =
        fs::exists(name) ? name : std::string(RACETICK_DATA_DIR) + "/tracks/" + name + ".json";
    out.push_back(load_track_map(p));
  }
  return out;
}

void write_yaml(const fs::path& out) {
  std::ofstream y(out / "data.yaml");
  y << "# racetick gate dataset (tools/gate_dataset), Ultralytics YOLO pose layout\n"
    << "path: " << fs::absolute(out).string() << "\n"
    << "train: images/train\nval: images/val\ntest: images/test\n"
    << "kpt_shape: [4, 3]  # inner corners TL TR BR BL as the image shows them\n"
    << "flip_idx: [1, 0, 3, 2]\n"
    << "names:\n  0: gate\n";
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  const fs::path out(a.out);
  fs::create_directories(out / "images" / a.split);
  fs::create_directories(out / "labels" / a.split);
  write_yaml(out);
  const std::vector<sim::Track> tracks = tracks_for(a);
  std::ofstream truth(out / ("truth_" + a.split + ".jsonl"));
  const Camera pinhole = Camera::ai_grand_prix();
  const int W = pinhole.intrinsics.width_px, H = pinhole.intrinsics.height_px;
  sim::Rng rng(sim::hash_words(a.seed, 0x64617461ull));
  cv::Mat frame;
  int labels = 0;
  for (int chunk = 0; chunk * a.chunk < a.frames; ++chunk) {
    // A renderer per chunk: its own seed (distractor placement, noise), look and randomisation.
    const sim::Track& track = tracks[static_cast<std::size_t>(rng.next_u64() % tracks.size())];
    sim::RenderConfig rc;
    rc.look = rng.uniform() < a.vq2 ? sim::Look::vq2 : sim::Look::vq1;
    rc.randomise.enabled = rng.uniform() < a.randomised;
    if (rc.randomise.enabled && rng.uniform() < 0.5) rc.distractors = static_cast<int>(rng.uniform(0, 20));
    const std::uint64_t rseed = sim::hash_words(a.seed, static_cast<std::uint64_t>(chunk), 0x726e64ull);
    Camera camera = pinhole;
    sim::Rng lens_rng(sim::hash_words(a.seed, static_cast<std::uint64_t>(chunk), 0x6c656e73ull));
    if (a.distorted > 0.0 && lens_rng.uniform() < a.distorted)
      camera.intrinsics.distortion = sim::random_lens_distortion(camera.intrinsics, lens_rng);
    const bool distorted = camera.intrinsics.has_distortion();
    sim::Renderer renderer(camera, GateModel{}, rc, rseed);
    for (int i = 0; i < a.chunk && chunk * a.chunk + i < a.frames; ++i) {
      const int index = a.first + chunk * a.chunk + i;
      const Eigen::Isometry3d T_wb =
          sim::dataset_pose(track, rng, {a.rolled, a.max_roll_deg * std::numbers::pi / 180.0});
      const sim::FrameTruth ft = renderer.render(track, T_wb, static_cast<std::uint64_t>(index), frame);
      char name[32];
      std::snprintf(name, sizeof name, "%06d", index);
      const fs::path img = out / "images" / a.split / (std::string(name) + "." + a.format);
      if (a.format == "jpg")
        cv::imwrite(img.string(), frame, {cv::IMWRITE_JPEG_QUALITY, 95});
      else
        cv::imwrite(img.string(), frame);
      std::ofstream lab(out / "labels" / a.split / (std::string(name) + ".txt"));
      truth << "{\"image\":\"" << name << "." << a.format << "\",\"track\":\"" << track.name
            << "\",\"look\":\"" << (rc.look == sim::Look::vq2 ? "vq2" : "vq1")
            << "\",\"randomised\":" << (rc.randomise.enabled ? "true" : "false");
      if (distorted) {  // the lens the corners were projected through (k1 k2 p1 p2 k3)
        const auto& d = camera.intrinsics.distortion;
        char buf[160];
        std::snprintf(buf, sizeof buf, ",\"distortion\":[%.6g,%.6g,%.6g,%.6g,%.6g]", d[0], d[1], d[2], d[3],
                      d[4]);
        truth << buf;
      }
      truth << ",\"gates\":[";
      bool first = true;
      for (const sim::GateTruth& g : ft.gates) {
        if (!sim::labelled(g, W, H)) continue;
        lab << sim::yolo_pose_label(g, W, H) << "\n";
        ++labels;
        const sim::ImageCorners c = sim::image_ordered(g);
        char buf[256];
        std::snprintf(buf, sizeof buf,
                      "%s{\"id\":%d,\"fully_visible\":%s,\"inner_width_px\":%.3f,\"range_m\":%.3f,\"kp_px\":["
                      "%.4f,%.4f,%.4f,"
                      "%.4f,%.4f,%.4f,%.4f,%.4f]}",
                      first ? "" : ",", g.gate_id, g.fully_visible ? "true" : "false", g.inner_width_px,
                      g.p_cam_gate_m.norm(), c.px[0].x(), c.px[0].y(), c.px[1].x(), c.px[1].y(), c.px[2].x(),
                      c.px[2].y(), c.px[3].x(), c.px[3].y());
        truth << buf;
        first = false;
      }
      truth << "]}\n";
    }
  }
  std::printf("gate_dataset: %d frames, %d gate labels -> %s (split %s)\n", a.frames, labels,
              fs::absolute(out).string().c_str(), a.split.c_str());
  return 0;
}
