#include "agriloc/eval/plot.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <stdexcept>

namespace agriloc::eval {
namespace {

constexpr int kBins = 64;             // colour quantisation of the segments
constexpr double kMinStepPx = 0.7;    // drop polyline points closer than this
constexpr int kBarPx = 16;
constexpr int kGutterPx = 90;         // colour bar + labels right of a panel
constexpr int kTitlePx = 34;
constexpr int kMarginPx = 12;

std::string f2(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f", v);
  return b;
}

/// Jet-like colour map (blue, cyan, green, yellow, red) at u in [0, 1].
std::string colour(double u) {
  u = std::clamp(u, 0.0, 1.0);
  const std::array<std::array<double, 3>, 5> stops{{{0, 0, 255}, {0, 200, 255}, {0, 190, 0}, {255, 220, 0}, {230, 0, 0}}};
  const double x = u * 4.0;
  const auto i = std::min<std::size_t>(3, static_cast<std::size_t>(x));
  const double t = x - static_cast<double>(i);
  char b[16];
  std::snprintf(b, sizeof b, "#%02x%02x%02x", static_cast<unsigned>(std::lround(stops[i][0] + t * (stops[i + 1][0] - stops[i][0]))),
                static_cast<unsigned>(std::lround(stops[i][1] + t * (stops[i + 1][1] - stops[i][1]))),
                static_cast<unsigned>(std::lround(stops[i][2] + t * (stops[i + 1][2] - stops[i][2]))));
  return b;
}

std::string base64(const std::vector<unsigned char>& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < in.size(); i += 3) {
    const unsigned v = (static_cast<unsigned>(in[i]) << 16) |
                       (i + 1 < in.size() ? static_cast<unsigned>(in[i + 1]) << 8 : 0U) |
                       (i + 2 < in.size() ? static_cast<unsigned>(in[i + 2]) : 0U);
    out += k[(v >> 18) & 63U];
    out += k[(v >> 12) & 63U];
    out += i + 1 < in.size() ? k[(v >> 6) & 63U] : '=';
    out += i + 2 < in.size() ? k[v & 63U] : '=';
  }
  return out;
}

void put_u32(std::vector<unsigned char>& b, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b.push_back(static_cast<unsigned char>((v >> (8 * i)) & 0xFFU));
}
void put_u16(std::vector<unsigned char>& b, std::uint16_t v) {
  b.push_back(static_cast<unsigned char>(v & 0xFFU));
  b.push_back(static_cast<unsigned char>(v >> 8));
}

/// Downsampled 8-bit greyscale BMP of the map (bottom-up rows = map rows).
std::vector<unsigned char> map_bmp(const OccupancyGrid& g, int max_px, int& w_out, int& h_out) {
  const int f = std::max(1, static_cast<int>(std::ceil(static_cast<double>(std::max(g.width(), g.height())) / max_px)));
  const int w = (g.width() + f - 1) / f;
  const int h = (g.height() + f - 1) / f;
  const int stride = (w + 3) / 4 * 4;
  std::vector<unsigned char> b;
  const auto data_size = static_cast<std::uint32_t>(stride * h);
  b.push_back('B');
  b.push_back('M');
  put_u32(b, 14 + 40 + 1024 + data_size);
  put_u32(b, 0);
  put_u32(b, 14 + 40 + 1024);
  put_u32(b, 40);
  put_u32(b, static_cast<std::uint32_t>(w));
  put_u32(b, static_cast<std::uint32_t>(h));  // positive: bottom-up
  put_u16(b, 1);
  put_u16(b, 8);
  put_u32(b, 0);
  put_u32(b, data_size);
  put_u32(b, 2835);
  put_u32(b, 2835);
  put_u32(b, 256);
  put_u32(b, 0);
  for (unsigned i = 0; i < 256; ++i) {
    for (int c = 0; c < 3; ++c) b.push_back(static_cast<unsigned char>(i));
    b.push_back(0);
  }
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < stride; ++c) {
      int grey = 255;
      if (c < w) {
        for (int rr = r * f; rr < std::min(g.height(), (r + 1) * f); ++rr) {
          for (int cc = c * f; cc < std::min(g.width(), (c + 1) * f); ++cc) {
            const int v = g.at(cc, rr);
            const int gv = v < 0 ? 215 : 255 - static_cast<int>(std::lround(v * 2.2));
            grey = std::min(grey, gv);
          }
        }
      }
      b.push_back(static_cast<unsigned char>(grey));
    }
  }
  w_out = w;
  h_out = h;
  return b;
}

struct View {
  double x0{0}, y0{0}, x1{1}, y1{1};
  double scale{1};  // px per m
  int w{1}, h{1};
};

class Panel {
 public:
  Panel(const View& v, double ox, double oy) : v_(v), ox_(ox), oy_(oy) {}
  [[nodiscard]] double px(double x) const { return ox_ + (x - v_.x0) * v_.scale; }
  [[nodiscard]] double py(double y) const { return oy_ + (v_.y1 - y) * v_.scale; }

  /// Polyline through points [b, e] of `pts`, decimated.
  [[nodiscard]] std::string polyline(const std::vector<Eigen::Isometry3d>& pts, std::size_t b, std::size_t e,
                                     const std::string& style) const {
    std::string s = "<polyline fill=\"none\" " + style + " points=\"";
    double lx = 1e300;
    double ly = 1e300;
    for (std::size_t i = b; i <= e; ++i) {
      const double x = px(pts[i].translation().x());
      const double y = py(pts[i].translation().y());
      if (i != b && i != e && std::hypot(x - lx, y - ly) < kMinStepPx) continue;
      s += f2(x) + "," + f2(y) + " ";
      lx = x;
      ly = y;
    }
    return s + "\"/>\n";
  }

 private:
  View v_;
  double ox_;
  double oy_;
};

std::string text(double x, double y, const std::string& t, int size = 13, const char* anchor = "start") {
  return "<text x=\"" + f2(x) + "\" y=\"" + f2(y) + "\" font-size=\"" + std::to_string(size) +
         "\" text-anchor=\"" + anchor + "\">" + t + "</text>\n";
}

std::string escape(const std::string& s) {
  std::string o;
  for (const char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

std::string stat_line(const char* what, const Statistics& s) {
  char b[160];
  std::snprintf(b, sizeof b, "%s RMSE %.3f m, mean %.3f, max %.3f", what, s.rmse, s.mean, s.max);
  return b;
}

}  // namespace

std::string plot_svg(const std::vector<LabelledResult>& results, const PlotOptions& o) {
  if (results.empty()) throw std::invalid_argument("plot: no results");
  View v;
  const bool draw_map = o.map != nullptr && !o.map->empty() && std::abs(o.map->origin().yaw) < 1e-9;
  if (draw_map) {
    v.x0 = o.map->origin().x;
    v.y0 = o.map->origin().y;
    v.x1 = v.x0 + o.map->width() * o.map->resolution();
    v.y1 = v.y0 + o.map->height() * o.map->resolution();
  } else {
    v.x0 = v.y0 = std::numeric_limits<double>::infinity();
    v.x1 = v.y1 = -std::numeric_limits<double>::infinity();
    for (const LabelledResult& r : results) {
      for (const auto* traj : {&r.result->ref, &r.result->est}) {
        for (const Eigen::Isometry3d& p : *traj) {
          v.x0 = std::min(v.x0, p.translation().x());
          v.x1 = std::max(v.x1, p.translation().x());
          v.y0 = std::min(v.y0, p.translation().y());
          v.y1 = std::max(v.y1, p.translation().y());
        }
      }
    }
    const double m = 0.05 * std::max({v.x1 - v.x0, v.y1 - v.y0, 1.0});
    v.x0 -= m;
    v.x1 += m;
    v.y0 -= m;
    v.y1 += m;
  }
  v.w = o.panel_px;
  v.scale = v.w / (v.x1 - v.x0);
  v.h = static_cast<int>(std::lround((v.y1 - v.y0) * v.scale));
  const int cell_w = v.w + kGutterPx;
  const int cell_h = v.h + kTitlePx + kMarginPx;
  const int head = o.title.empty() ? kMarginPx : kMarginPx + 24;
  const int total_w = kMarginPx + 2 * cell_w;
  const int total_h = head + static_cast<int>(results.size()) * cell_h + 24;

  std::string s;
  s += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" xmlns:xlink=\"http://www.w3.org/1999/xlink\" width=\"" +
       std::to_string(total_w) + "\" height=\"" + std::to_string(total_h) + "\" viewBox=\"0 0 " +
       std::to_string(total_w) + " " + std::to_string(total_h) + "\" font-family=\"sans-serif\">\n";
  s += "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n<defs>\n";
  s += "<linearGradient id=\"cbar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\n";
  for (int i = 0; i <= 8; ++i) {
    s += "<stop offset=\"" + f2(i / 8.0) + "\" stop-color=\"" + colour(i / 8.0) + "\"/>\n";
  }
  s += "</linearGradient>\n";
  if (draw_map) {
    int bw = 0;
    int bh = 0;
    const std::vector<unsigned char> bmp = map_bmp(*o.map, o.max_map_px, bw, bh);
    // The raster covers whole blocks: it may extend a little past the map.
    const double f = std::ceil(static_cast<double>(std::max(o.map->width(), o.map->height())) / o.max_map_px);
    const double img_w = bw * f * o.map->resolution() * v.scale;
    const double img_h = bh * f * o.map->resolution() * v.scale;
    s += "<image id=\"map\" x=\"0\" y=\"" + f2(v.h - img_h) + "\" width=\"" + f2(img_w) + "\" height=\"" + f2(img_h) +
         "\" preserveAspectRatio=\"none\" style=\"image-rendering:pixelated\" xlink:href=\"data:image/bmp;base64," +
         base64(bmp) + "\"/>\n";
  }
  s += "</defs>\n";
  if (!o.title.empty()) s += text(kMarginPx, kMarginPx + 16, escape(o.title), 16);

  for (std::size_t ri = 0; ri < results.size(); ++ri) {
    const EvalResult& e = *results[ri].result;
    const std::string label = escape(results[ri].label);
    for (int panel = 0; panel < 2; ++panel) {
      const Metric& m = panel == 0 ? e.ape : e.rpe;
      const double ox = kMarginPx + panel * cell_w;
      const double oy = head + static_cast<double>(ri) * cell_h + kTitlePx;
      const Panel p(v, ox, oy);
      char title[256];
      if (panel == 0) {
        std::snprintf(title, sizeof title, "(%c) APE %s%s", static_cast<char>('a' + 2 * ri), label.c_str(),
                      e.alignment ? " (aligned)" : "");
      } else {
        std::snprintf(title, sizeof title, "(%c) RPE %s, delta %g %s", static_cast<char>('a' + 2 * ri + 1),
                      label.c_str(), e.options.delta, e.options.delta_unit == DeltaUnit::kMeters ? "m" : "frames");
      }
      s += text(ox, oy - 20, title, 14);
      s += text(ox, oy - 5, stat_line("", m.stats), 11);
      s += "<g>\n<rect x=\"" + f2(ox) + "\" y=\"" + f2(oy) + "\" width=\"" + std::to_string(v.w) + "\" height=\"" +
           std::to_string(v.h) + "\" fill=\"#fafafa\" stroke=\"#888\"/>\n";
      if (draw_map) s += "<use xlink:href=\"#map\" x=\"" + f2(ox) + "\" y=\"" + f2(oy) + "\"/>\n";
      s += p.polyline(e.ref, 0, e.ref.size() - 1,
                      "stroke=\"#555\" stroke-width=\"1.2\" stroke-dasharray=\"4 3\" opacity=\"0.8\"");
      // Estimate: runs of segments with the same colour bin share one polyline.
      const double lo = m.stats.min;
      const double span = std::max(m.stats.max - m.stats.min, 1e-12);
      // Clamped before the cast: a huge coordinate makes errors (and the span)
      // infinite, so the ratio can be NaN or beyond int; those take the top bin.
      const auto bin_of = [&](double err) {
        const double f = (err - lo) / span * kBins;
        if (std::isnan(f) || f >= kBins - 1) return kBins - 1;
        return f > 0.0 ? static_cast<int>(f) : 0;
      };
      std::vector<std::pair<std::size_t, std::size_t>> segs;  // [i, j] point ranges, with their error index
      std::vector<double> seg_err;
      if (panel == 0) {
        for (std::size_t k = 0; k + 1 < e.est.size(); ++k) {
          segs.emplace_back(k, k + 1);
          seg_err.push_back(m.errors[k]);
        }
      } else {
        for (std::size_t k = 0; k < m.pairs.size(); ++k) {
          segs.push_back(m.pairs[k]);
          seg_err.push_back(m.errors[k]);
        }
      }
      for (std::size_t k = 0; k < segs.size();) {
        const int bin = bin_of(seg_err[k]);
        std::size_t k2 = k;
        while (k2 + 1 < segs.size() && bin_of(seg_err[k2 + 1]) == bin && segs[k2 + 1].first == segs[k2].second) ++k2;
        s += p.polyline(e.est, segs[k].first, segs[k2].second,
                        "stroke=\"" + colour((bin + 0.5) / kBins) + "\" stroke-width=\"2.2\" stroke-linecap=\"round\"");
        k = k2 + 1;
      }
      s += "</g>\n";
      // Colour bar.
      const double bx = ox + v.w + 10;
      s += "<rect x=\"" + f2(bx) + "\" y=\"" + f2(oy) + "\" width=\"" + std::to_string(kBarPx) + "\" height=\"" +
           std::to_string(v.h) + "\" fill=\"url(#cbar)\" stroke=\"#444\"/>\n";
      for (int t = 0; t <= 4; ++t) {
        const double val = lo + span * t / 4.0;
        const double y = oy + v.h - v.h * t / 4.0;
        char b[32];
        std::snprintf(b, sizeof b, "%.3f", val);
        s += text(bx + kBarPx + 4, y + 4, b, 11);
      }
      s += text(bx, oy - 5, "[m]", 11);
    }
  }
  s += text(kMarginPx, total_h - 8,
            "dashed grey: ground truth; coloured: estimate (blue = low error, red = high)" +
                std::string(draw_map ? "; map underneath" : ""),
            12);
  s += "</svg>\n";
  return s;
}

void write_plot(const std::string& path, const std::vector<LabelledResult>& results, const PlotOptions& options) {
  const std::string svg = plot_svg(results, options);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(path + ": cannot create file");
  out << svg;
  out.flush();
  if (!out) throw std::runtime_error(path + ": write failed");
}

}  // namespace agriloc::eval
