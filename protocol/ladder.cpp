#include "ladder.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "core/text.h"

namespace showroom::protocol {

nlohmann::json ladder_json(const LadderResult& l) {
  nlohmann::json rungs = nlohmann::json::array();
  for (auto& r : l.rungs) {
    rungs.push_back({{"rung", r.rung},
                     {"gpu_ms", {{"median", r.median_ms}, {"min", r.min_ms}, {"max", r.max_ms}}},
                     {"cpu_ms", r.cpu_median_ms},  // of gpu_ms: the CPU stages' wall time (median)
                     {"error", {{"rmse", r.error.rmse}, {"psnr_db", r.error.psnr_db}, {"max_abs", r.error.max_abs},
                                {"ssim", r.error.ssim}, {"mean", r.error.mean}}}});
    // Costs more than another rung and is no more accurate: it does not pay for itself.
    if (!r.dominated_by.empty()) rungs.back()["dominated_by"] = r.dominated_by;
  }
  return {{"effect", l.effect},
          {"output", l.output},
          {"width", l.width},
          {"height", l.height},
          {"frames", l.frames},
          {"pixels", l.pixels},
          {"truth", l.truth},
          {"block", l.block},
          {"reference", {{"rung", l.reference_rung}, {"ms", l.reference_ms}}},
          {"rungs", rungs}};
}

std::vector<uint8_t> ladder_heat_map(const LadderRung& r, float top) {
  const std::vector<float>& e = r.abs_error;
  std::vector<uint8_t> rgba(e.size() * 4);
  for (size_t i = 0; i < e.size(); ++i) {
    float t = std::isfinite(e[i]) ? std::clamp(e[i] / top, 0.0f, 1.0f) : 1.0f;
    rgba[i * 4 + 0] = uint8_t(255 * std::min(1.0f, 3 * t));
    rgba[i * 4 + 1] = uint8_t(255 * std::clamp(3 * t - 1, 0.0f, 1.0f));
    rgba[i * 4 + 2] = uint8_t(255 * std::clamp(3 * t - 2, 0.0f, 1.0f));
    rgba[i * 4 + 3] = 255;
  }
  return rgba;
}

float ladder_heat_top(const LadderResult& l) {
  float top = 1e-6f;
  for (auto& r : l.rungs)
    if (std::isfinite(r.error.max_abs)) top = std::max(top, float(r.error.max_abs));
  return top;
}

namespace {
std::string num(double v, int digits = 3) {
  std::ostringstream os;
  os.precision(digits);
  os << v;
  return os.str();
}
std::string xml(const std::string& s) {
  std::string out;
  for (char c : printable(s)) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else if (c == '"') out += "&quot;";
    else out += c;
  }
  return out;
}
}  // namespace

std::string ladder_svg(const LadderResult& l) {
  const double W = 640, H = 420, left = 70, right = 30, top = 40, bottom = 60;
  double max_ms = 1e-3, max_err = 1e-6;
  for (auto& r : l.rungs) max_ms = std::max(max_ms, r.median_ms), max_err = std::max(max_err, r.error.rmse);
  max_ms *= 1.1, max_err *= 1.15;
  auto X = [&](double ms) { return left + (W - left - right) * ms / max_ms; };
  auto Y = [&](double e) { return H - bottom - (H - top - bottom) * e / max_err; };
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W << ' ' << H
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s << "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  s << "<text x=\"" << W / 2 << "\" y=\"22\" text-anchor=\"middle\" font-size=\"14\">" << xml(l.effect) << ": error against "
    << xml(l.reference_rung) << " (" << xml(l.output) << ", " << l.width << "x" << l.height << ") and GPU time</text>\n";
  // Axes with five ticks each.
  s << "<line x1=\"" << left << "\" y1=\"" << H - bottom << "\" x2=\"" << W - right << "\" y2=\"" << H - bottom
    << "\" stroke=\"black\"/>\n<line x1=\"" << left << "\" y1=\"" << top << "\" x2=\"" << left << "\" y2=\"" << H - bottom
    << "\" stroke=\"black\"/>\n";
  for (int i = 0; i <= 5; ++i) {
    double ms = max_ms * i / 5, e = max_err * i / 5;
    s << "<text x=\"" << X(ms) << "\" y=\"" << H - bottom + 16 << "\" text-anchor=\"middle\">" << num(ms) << "</text>\n";
    s << "<text x=\"" << left - 6 << "\" y=\"" << Y(e) + 4 << "\" text-anchor=\"end\">" << num(e) << "</text>\n";
  }
  s << "<text x=\"" << (left + W - right) / 2 << "\" y=\"" << H - 18 << "\" text-anchor=\"middle\">"
    << (l.truth == "model" ? "GPU ms" : "ms, GPU and CPU") << " (median of " << l.frames
    << " frames, the passes the effect runs or changes)</text>\n";
  s << "<text transform=\"translate(18 " << (top + H - bottom) / 2 << ") rotate(-90)\" text-anchor=\"middle\">RMSE against "
    << xml(l.reference_rung) << "</text>\n";
  // The Pareto front: rungs no other rung beats in both time and error, joined by time.
  std::vector<const LadderRung*> sorted;
  for (auto& r : l.rungs) sorted.push_back(&r);
  std::sort(sorted.begin(), sorted.end(), [](auto* a, auto* b) { return a->median_ms < b->median_ms; });
  std::vector<const LadderRung*> front;
  double best = 1e300;
  for (auto* r : sorted)
    if (r->error.rmse < best) front.push_back(r), best = r->error.rmse;
  if (front.size() > 1) {
    s << "<polyline fill=\"none\" stroke=\"#c33\" stroke-width=\"1.5\" points=\"";
    for (auto* r : front) s << X(r->median_ms) << ',' << Y(r->error.rmse) << ' ';
    s << "\"/>\n";
  }
  // Labels beside their points, moved down a line at a time while they would overlap one placed
  // before (about 7 px per character at the chart's 12 px font).
  std::vector<std::array<double, 4>> placed;  // x0, y0, x1, y1 of each label's box
  for (auto& r : l.rungs) {
    bool on_front = std::find(front.begin(), front.end(), &r) != front.end();
    double x = X(r.median_ms) + 7, y = Y(r.error.rmse) - 6, w = 7.0 * double(r.rung.size());
    auto overlaps = [&](double ty) {
      return std::any_of(placed.begin(), placed.end(), [&](const auto& b) {
        return x < b[2] && x + w > b[0] && ty - 12 < b[3] && ty > b[1];
      });
    };
    for (int k = 0; k < 8 && overlaps(y); ++k) y += 14;
    placed.push_back({x, y - 12, x + w, y});
    s << "<circle cx=\"" << X(r.median_ms) << "\" cy=\"" << Y(r.error.rmse) << "\" r=\"4\" fill=\"" << (on_front ? "#c33" : "#555")
      << "\"/>\n<text x=\"" << x << "\" y=\"" << y << "\">" << xml(r.rung) << "</text>\n";
  }
  s << "<text x=\"" << W - right << "\" y=\"" << top << "\" text-anchor=\"end\" fill=\"#c33\">Pareto front</text>\n";
  s << "</svg>\n";
  return s.str();
}

}  // namespace showroom::protocol
