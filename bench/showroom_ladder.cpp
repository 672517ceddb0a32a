// showroom-ladder: the ladder of one effect on a scene, in-process (no daemon): ladder.json (the
// shape of GET /v1/ladder), ladder.svg (the chart), one heat map PNG of |rung - reference| per
// rung, and index.html that shows them together.
//   showroom-ladder [--scene FILE.glb|.gltf] [--effect ao|quality] [--frames 5] [--truth auto|model|path|direct]
//                   [--out DIR] [render options]
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "image_encode.h"
#include "ladder.h"
#include "options.h"
#include "problem.h"
#include "render_params.h"
#include "renderer.h"
#include "scene/bundle.h"
#include "scene/default_scene.h"
#include "scene/gltf_import.h"

using namespace showroom;

namespace {
int usage() {
  std::fprintf(stderr,
               "usage: showroom-ladder [--scene FILE] [--effect ao|quality] [--frames N] [--truth auto|model|path|direct]\n"
               "                       [--out DIR] [--device NAME]\n"
               "       and the render options for size and camera:\n%s",
               protocol::options_usage().c_str());
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, effect = "ao", out = "ladder", device;
  uint32_t frames = 5;
  LadderTruth truth = LadderTruth::automatic;
  std::map<std::string, std::string> query;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") return usage();
    if (i + 1 >= argc || a.rfind("--", 0) != 0) return usage();
    std::string v = argv[++i];
    if (a == "--scene") scene_path = v;
    else if (a == "--effect") effect = v;
    else if (a == "--frames") frames = uint32_t(std::max(1, std::atoi(v.c_str())));
    else if (a == "--out") out = v;
    else if (a == "--truth") {
      auto t = ladder_truth_from(v);
      if (!t) return usage();
      truth = *t;
    }
    else if (a == "--device") device = v;
    else if (protocol::find_option(a.substr(2))) query[a.substr(2)] = v;
    else return usage();
  }
  try {
    protocol::RenderParams params = protocol::RenderParams::from_query(query, protocol::Limits{});
    vk::ContextOptions opts;
    opts.device_name = device;
    Renderer renderer(opts);
    scene::Scene scene;
    if (scene_path.empty()) {
      scene = scene::default_scene();
    } else {
      std::ifstream in(scene_path, std::ios::binary);
      if (!in) throw std::runtime_error("cannot read " + scene_path);
      std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
      scene::Bundle bundle;  // a .gltf's files from its folder
      auto dir = std::filesystem::path(scene_path).parent_path();
      if (scene_path.size() > 5 && scene_path.substr(scene_path.size() - 5) == ".gltf")
        for (auto& f : std::filesystem::recursive_directory_iterator(dir.empty() ? "." : dir))
          if (f.is_regular_file()) {
            std::ifstream fi(f.path(), std::ios::binary);
            bundle.files[std::filesystem::relative(f.path(), dir.empty() ? "." : dir).generic_string()] =
                std::vector<uint8_t>((std::istreambuf_iterator<char>(fi)), {});
          }
      scene = scene::import_gltf(bytes, bundle, RenderLimits{});
    }
    auto gpu = renderer.upload(scene);
    std::fprintf(stderr, "showroom-ladder: %s on %s, %ux%u, %u frames per rung, reference first...\n", effect.c_str(),
                 scene_path.empty() ? "the default scene" : scene_path.c_str(), uint32_t(params.width), uint32_t(params.height),
                 frames);
    LadderResult l = renderer.ladder(*gpu, params.frame_settings(), effect, frames, truth, [](const LadderStep& s) {
      if (!s.rung)
        std::fprintf(stderr, "  [%zu/%zu] %-16s %8.0f ms wall  (%.1f s)\n", s.done, s.total, s.name.c_str(), s.elapsed_ms,
                     s.elapsed_ms / 1000);
      else
        std::fprintf(stderr, "  [%zu/%zu] %-16s %8.2f ms       rmse %.4f  psnr %.2f dB  ssim %.4f  mean %+.1f%%  (%.1f s)\n",
                     s.done, s.total, s.name.c_str(), s.rung->median_ms, s.rung->error.rmse, s.rung->error.psnr_db,
                     s.rung->error.ssim, 100 * s.rung->error.mean, s.elapsed_ms / 1000);
    });
    for (auto& r : l.rungs)
      if (!r.dominated_by.empty())
        std::fprintf(stderr, "  %s costs at least what %s costs and is no more accurate against %s: it does not pay for itself\n",
                     r.rung.c_str(), r.dominated_by.c_str(), l.reference_rung.c_str());
    std::filesystem::create_directories(out);
    std::ofstream(out + "/ladder.json") << protocol::ladder_json(l).dump(2) << "\n";
    std::ofstream(out + "/ladder.svg") << protocol::ladder_svg(l);
    float top = protocol::ladder_heat_top(l);
    std::ofstream html(out + "/index.html");
    html << "<!doctype html><meta charset=utf-8><title>" << effect << " ladder</title>\n<body style=\"font-family:sans-serif\">\n"
         << "<h1>" << effect << ": what accuracy costs</h1>\n<p>truth: " << l.truth << ". " << l.width << "x" << l.height << ", " << l.pixels
         << " pixels where the effect applies; the reference (" << l.reference_rung << ") took " << l.reference_ms
         << " ms.</p>\n<img src=\"ladder.svg\">\n"
         << "<table border=1 cellpadding=4><tr><th>rung<th>ms (median, min, max)<th>RMSE<th>PSNR dB<th>max abs<th>SSIM<th>pays for itself"
         << "<th>|rung - " << l.reference_rung << "| (white: " << top << ")</tr>\n";
    for (auto& r : l.rungs) {
      RenderResult img;
      img.format = ImageFormat::png;
      img.width = l.width;
      img.height = l.height;
      img.rgba8 = protocol::ladder_heat_map(r, top);
      auto png = encode_image(img);
      std::string name = "error-" + r.rung + ".png";
      std::ofstream(out + "/" + name, std::ios::binary).write(reinterpret_cast<const char*>(png.data()), png.size());
      html << "<tr><td>" << r.rung << "<td>" << r.median_ms << " (" << r.min_ms << ", " << r.max_ms << ")<td>" << r.error.rmse
           << "<td>" << r.error.psnr_db << "<td>" << r.error.max_abs << "<td>" << r.error.ssim << "<td>"
           << (r.dominated_by.empty() ? "yes" : "no: " + r.dominated_by + " is cheaper and as accurate") << "<td><img src=\"" << name
           << "\" width=256></tr>\n";
    }
    html << "</table>\n";
    std::fprintf(stderr, "showroom-ladder: wrote %s/{ladder.json,ladder.svg,index.html} and %zu heat maps\n", out.c_str(), l.rungs.size());
    return 0;
  } catch (const protocol::Problem& p) {
    std::fprintf(stderr, "showroom-ladder: %s\n", p.detail().c_str());
  } catch (const RenderError& e) {
    std::fprintf(stderr, "showroom-ladder: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "showroom-ladder: %s\n", e.what());
  }
  return 1;
}
