// SPDX-License-Identifier: MIT
#include "bluenoise/svg_plot.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <tuple>
#include <unordered_map>

#include "bluenoise/errors.h"

namespace bluenoise {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// printf-style formatting into a std::string (core does not depend on fmt).
template <class... Args>
std::string format(const char* pattern, Args... args) {
  std::array<char, 512> buffer{};
  const int written = std::snprintf(buffer.data(), buffer.size(), pattern, args...);
  return std::string(buffer.data(), static_cast<std::size_t>(std::clamp(written, 0, 511)));
}

std::string escape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string header(int width, int height) {
  return format(
             "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg "
             "xmlns=\"http://www.w3.org/2000/svg\" "
             "width=\"%d\" height=\"%d\" viewBox=\"0 0 %d %d\" font-family=\"sans-serif\" "
             "font-size=\"12\">\n",
             width, height, width, height) +
         format("<rect width=\"%d\" height=\"%d\" fill=\"white\"/>\n", width, height);
}

/// Tick positions covering [lo, hi] with a 1-2-5 step, about `target` of them.
std::vector<double> ticks(double lo, double hi, int target) {
  const double range = hi - lo;
  if (!(range > 0.0)) return {lo};
  const double raw = range / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  std::vector<double> out;
  for (double t = std::ceil(lo / step) * step; t <= hi + 1e-9 * range; t += step)
    out.push_back(std::abs(t) < 1e-12 * range ? 0.0 : t);
  return out;
}

std::string tick_label(double v) {
  if (v != 0.0 && (std::abs(v) >= 1e5 || std::abs(v) < 1e-3)) return format("%.1e", v);
  std::string s = format("%.4f", v);
  while (s.back() == '0') s.pop_back();
  if (s.back() == '.') s.pop_back();
  return s;
}

/// Plot frame: data ranges mapped to the pixel box inside the margins.
struct Frame {
  double x0, x1, y0, y1;  // data range
  double left, right, top, bottom;
  [[nodiscard]] double px(double x) const { return left + (x - x0) / (x1 - x0) * (right - left); }
  [[nodiscard]] double py(double y) const {
    return bottom - (std::clamp(y, y0, y1) - y0) / (y1 - y0) * (bottom - top);
  }
};

std::string axes(const Frame& f, const std::string& title, const std::string& x_label,
                 const std::string& y_label, int width, int height) {
  std::string out;
  out += format(
      "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"none\" "
      "stroke=\"#444\"/>\n",
      f.left, f.top, f.right - f.left, f.bottom - f.top);
  for (double t : ticks(f.x0, f.x1, 6)) {
    const double x = f.px(t);
    out += format("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#444\"/>\n", x,
                  f.bottom, x, f.bottom + 4);
    out += format("<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"middle\">", x, f.bottom + 17) +
           tick_label(t) + "</text>\n";
  }
  for (double t : ticks(f.y0, f.y1, 6)) {
    const double y = f.py(t);
    out += format("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#444\"/>\n",
                  f.left - 4, y, f.left, y);
    out += format("<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"end\">", f.left - 6, y + 4) +
           tick_label(t) + "</text>\n";
  }
  out += format("<text x=\"%.1f\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">", width / 2.0) +
         escape(title) + "</text>\n";
  out += format("<text x=\"%.1f\" y=\"%d\" text-anchor=\"middle\">", (f.left + f.right) / 2.0,
                height - 8) +
         escape(x_label) + "</text>\n";
  out +=
      format("<text x=\"14\" y=\"%.1f\" text-anchor=\"middle\" transform=\"rotate(-90 14 %.1f)\">",
             (f.top + f.bottom) / 2.0, (f.top + f.bottom) / 2.0) +
      escape(y_label) + "</text>\n";
  return out;
}

Frame make_frame(double x0, double x1, double y0, double y1, int width, int height) {
  if (!(x1 > x0)) x1 = x0 + 1.0;
  if (!(y1 > y0)) {
    y0 -= 0.5;
    y1 = y0 + 1.0;
  }
  return {x0, x1, y0, y1, 62.0, width - 14.0, 30.0, height - 42.0};
}

}  // namespace

std::string line_plot_svg(const LinePlot& plot) {
  double x0 = kInf, x1 = -kInf, y0 = kInf, y1 = -kInf;
  for (const PlotSeries& s : plot.series) {
    if (s.x.size() != s.y.size())
      throw Error(ErrorCode::Usage, "plot '" + plot.title + "': series '" + s.label +
                                        "' has x and y of different lengths");
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      x0 = std::min(x0, s.x[i]);
      x1 = std::max(x1, s.x[i]);
      y0 = std::min(y0, s.y[i]);
      y1 = std::max(y1, s.y[i]);
    }
  }
  if (!std::isfinite(x0)) x0 = 0.0, x1 = 1.0, y0 = 0.0, y1 = 1.0;
  const Frame f =
      make_frame(plot.x_min.value_or(x0), plot.x_max.value_or(x1), plot.y_min.value_or(y0),
                 plot.y_max.value_or(y1), plot.width, plot.height);
  std::string out = header(plot.width, plot.height);
  for (double r : plot.reference_y) {
    if (r < f.y0 || r > f.y1) continue;
    out += format(
        "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" stroke=\"#bbb\" "
        "stroke-dasharray=\"2 3\"/>\n",
        f.left, f.py(r), f.right, f.py(r));
  }
  out += axes(f, plot.title, plot.x_label, plot.y_label, plot.width, plot.height);
  int legend_row = 0;
  for (const PlotSeries& s : plot.series) {
    const std::string style =
        format("fill=\"none\" stroke=\"%s\" stroke-width=\"1.6\"", escape(s.color).c_str()) +
        (s.dashed ? " stroke-dasharray=\"6 4\"" : "");
    std::string points;
    auto flush = [&] {
      if (!points.empty()) out += "<polyline " + style + " points=\"" + points + "\"/>\n";
      points.clear();
    };
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || s.x[i] < f.x0 || s.x[i] > f.x1) {
        flush();
        continue;
      }
      points += format("%.1f,%.1f ", f.px(s.x[i]), f.py(s.y[i]));
    }
    flush();
    if (s.label.empty()) continue;
    const double ly = f.top + 14.0 + 16.0 * legend_row++;
    out += format("<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" ", f.right - 190, ly - 4,
                  f.right - 165, ly - 4) +
           style + "/>\n";
    out +=
        format("<text x=\"%.1f\" y=\"%.1f\">", f.right - 160, ly) + escape(s.label) + "</text>\n";
  }
  out += "</svg>\n";
  return out;
}

std::string histogram_svg(const Histogram& h) {
  if (h.bins < 1) throw Error(ErrorCode::Usage, "histogram '" + h.title + "': bins must be >= 1");
  if (!(h.hi > h.lo)) throw Error(ErrorCode::Usage, "histogram '" + h.title + "': hi <= lo");
  std::vector<std::size_t> counts(static_cast<std::size_t>(h.bins), 0);
  for (double v : h.values) {
    if (!std::isfinite(v)) continue;
    const double k = std::floor((v - h.lo) / (h.hi - h.lo) * h.bins);
    ++counts[static_cast<std::size_t>(std::clamp(k, 0.0, double(h.bins - 1)))];
  }
  const double top = static_cast<double>(*std::max_element(counts.begin(), counts.end()));
  const Frame f = make_frame(h.lo, h.hi, 0.0, std::max(1.0, top * 1.05), h.width, h.height);
  std::string out = header(h.width, h.height);
  const double bw = (h.hi - h.lo) / h.bins;
  for (std::size_t k = 0; k < counts.size(); ++k) {
    const double xa = f.px(h.lo + static_cast<double>(k) * bw);
    const double xb = f.px(h.lo + static_cast<double>(k + 1) * bw);
    const double y = f.py(static_cast<double>(counts[k]));
    out += format(
        "<rect x=\"%.1f\" y=\"%.1f\" width=\"%.1f\" height=\"%.1f\" fill=\"%s\" stroke=\"white\" "
        "stroke-width=\"0.5\"/>\n",
        xa, y, std::max(0.0, xb - xa), f.bottom - y, escape(h.color).c_str());
  }
  out += axes(f, h.title, h.x_label, h.y_label, h.width, h.height);
  out += "</svg>\n";
  return out;
}

namespace {

/// Vertex clustering on a cubic grid, coarsened until at most `max_triangles` remain.
TriangleMesh simplify_for_picture(const TriangleMesh& mesh, std::size_t max_triangles) {
  if (mesh.triangles.size() <= max_triangles) return mesh;
  const BoundingBox box = bounding_box(mesh.positions);
  const double diagonal = box.diagonal();
  double cells = std::sqrt(static_cast<double>(max_triangles)) * 1.2;
  for (;;) {
    const double size = diagonal / cells;
    std::unordered_map<std::uint64_t, Index> cluster;
    std::vector<Index> map(mesh.positions.size());
    TriangleMesh out;
    std::vector<double> weight;
    for (std::size_t v = 0; v < mesh.positions.size(); ++v) {
      std::uint64_t key = 0;
      for (int a = 0; a < 3; ++a)
        key = (key << 21) |
              static_cast<std::uint64_t>(std::floor((mesh.positions[v][a] - box.min[a]) / size));
      const auto [it, inserted] = cluster.emplace(key, static_cast<Index>(out.positions.size()));
      if (inserted) {
        out.positions.push_back(Vec3::Zero());
        weight.push_back(0.0);
      }
      map[v] = it->second;
      out.positions[it->second] += mesh.positions[v];
      weight[it->second] += 1.0;
    }
    for (std::size_t c = 0; c < out.positions.size(); ++c) out.positions[c] /= weight[c];
    std::map<std::array<Index, 3>, int> seen;
    for (const Triangle& t : mesh.triangles) {
      const Triangle m{map[t[0]], map[t[1]], map[t[2]]};
      if (m[0] == m[1] || m[1] == m[2] || m[0] == m[2]) continue;
      std::array<Index, 3> key = m;
      std::sort(key.begin(), key.end());
      if (seen.emplace(key, 0).second) out.triangles.push_back(m);
    }
    if (out.triangles.size() <= max_triangles || cells < 4.0) return out;
    cells *= 0.85;
  }
}

bool is_closed(const TriangleMesh& mesh) {
  std::map<std::pair<Index, Index>, int> count;
  for (const Triangle& t : mesh.triangles)
    for (int i = 0; i < 3; ++i) {
      const Index u = t[static_cast<std::size_t>(i)], v = t[static_cast<std::size_t>((i + 1) % 3)];
      ++count[{std::min(u, v), std::max(u, v)}];
    }
  return std::all_of(count.begin(), count.end(), [](const auto& e) { return e.second == 2; });
}

const char* class_color(const std::vector<VertexClass>* classes, std::size_t i) {
  if (classes == nullptr || i >= classes->size()) return "#000000";
  switch ((*classes)[i]) {
    case VertexClass::Corner:
      return "#d62728";
    case VertexClass::Sharp:
      return "#1f5fd6";
    case VertexClass::Smooth:
      return "#333333";
  }
  return "#000000";
}

/// The mesh as drawn: simplified when it has more than `max_triangles` drawn (front-facing, on a
/// closed mesh) triangles.
TriangleMesh mesh_to_draw(const TriangleMesh& input, const Vec3& view, bool cull,
                          std::size_t max_triangles) {
  std::size_t drawn = input.triangles.size();
  if (cull) {
    drawn = 0;
    for (std::size_t t = 0; t < input.triangles.size(); ++t)
      if (triangle_normal(input, t).dot(view) > 0.0) ++drawn;
  }
  const std::size_t budget = std::max<std::size_t>(max_triangles, 16);
  return drawn <= budget ? input
                         : simplify_for_picture(input, input.triangles.size() * budget /
                                                           std::max<std::size_t>(drawn, 1));
}

/// One dot and count per class, on the line at height y.
std::string class_legend(const std::vector<VertexClass>& classes, double y, double margin) {
  std::array<std::size_t, 3> counts{};
  for (VertexClass c : classes) ++counts[static_cast<std::size_t>(c)];
  const char* names[] = {"corner", "sharp", "smooth"};
  const VertexClass order[] = {VertexClass::Corner, VertexClass::Sharp, VertexClass::Smooth};
  std::string out;
  for (int k = 0; k < 3; ++k) {
    const std::vector<VertexClass> one{order[k]};
    const double x = margin + 120.0 * k;
    out += format("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"4\" fill=\"%s\"/>", x + 4, y - 4,
                  class_color(&one, 0)) +
           format("<text x=\"%.1f\" y=\"%.1f\">%s %zu</text>\n", x + 12, y, names[k],
                  counts[static_cast<std::size_t>(k)]);
  }
  return out;
}

}  // namespace

std::string mesh_points_svg(const TriangleMesh& input, const std::vector<Vec3>& points,
                            const std::vector<VertexClass>* classes,
                            const MeshPictureOptions& options) {
  if (input.triangles.empty()) throw Error(ErrorCode::Usage, "mesh picture: empty mesh");
  const Vec3 d = options.view.normalized();
  const bool cull = is_closed(input);
  const TriangleMesh mesh = mesh_to_draw(input, d, cull, options.max_triangles);
  Vec3 up = std::abs(d.z()) < 0.95 ? Vec3::UnitZ() : Vec3::UnitY();
  const Vec3 right = up.cross(d).normalized();
  up = d.cross(right);
  const Vec3 light = (d + 0.4 * up + 0.2 * right).normalized();

  // Screen box from all vertices.
  double u0 = kInf, u1 = -kInf, v0 = kInf, v1 = -kInf;
  for (const Vec3& p : mesh.positions) {
    u0 = std::min(u0, p.dot(right));
    u1 = std::max(u1, p.dot(right));
    v0 = std::min(v0, p.dot(up));
    v1 = std::max(v1, p.dot(up));
  }
  const double margin = 10.0;
  const double title_h = options.title.empty() ? 0.0 : 24.0;
  const double scale = (options.width - 2.0 * margin) / std::max(u1 - u0, 1e-300);
  const int height = static_cast<int>(std::ceil((v1 - v0) * scale + 2.0 * margin + title_h + 20.0));
  auto sx = [&](const Vec3& p) { return margin + (p.dot(right) - u0) * scale; };
  auto sy = [&](const Vec3& p) { return title_h + margin + (v1 - p.dot(up)) * scale; };

  // Items in depth order (far first): triangles by centroid, points slightly towards the viewer.
  struct Item {
    double depth;
    bool is_point;
    std::size_t index;
  };
  std::vector<Item> items;
  std::vector<double> shade(mesh.triangles.size(), 0.0);
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Vec3 n = triangle_normal(mesh, t);
    if (cull && n.dot(d) <= 0.0) continue;
    const Vec3 facing = n.dot(d) >= 0.0 ? n : Vec3(-n);
    shade[t] = 0.3 + 0.7 * std::max(0.0, facing.dot(light));
    const auto& tri = mesh.triangles[t];
    const Vec3 c = (mesh.positions[tri[0]] + mesh.positions[tri[1]] + mesh.positions[tri[2]]) / 3.0;
    items.push_back({c.dot(d), false, t});
  }
  const double lift = 0.01 * bounding_box(mesh.positions).diagonal();
  for (std::size_t i = 0; i < points.size(); ++i)
    items.push_back({points[i].dot(d) + lift, true, i});
  std::stable_sort(items.begin(), items.end(),
                   [](const Item& a, const Item& b) { return a.depth < b.depth; });

  std::string out = header(options.width, height);
  if (!options.title.empty())
    out += format("<text x=\"%.1f\" y=\"18\" text-anchor=\"middle\" font-size=\"14\">",
                  options.width / 2.0) +
           escape(options.title) + "</text>\n";
  const char* edge = options.draw_edges ? "#303030" : nullptr;
  for (const Item& item : items) {
    if (item.is_point) {
      const Vec3& p = points[item.index];
      out += format("<circle cx=\"%.1f\" cy=\"%.1f\" r=\"%.1f\" fill=\"%s\"/>\n", sx(p), sy(p),
                    options.point_radius, class_color(classes, item.index));
      continue;
    }
    const auto& tri = mesh.triangles[item.index];
    const int g = static_cast<int>(std::lround(225.0 * shade[item.index]));
    const std::string fill = format("#%02x%02x%02x", g, g, std::min(255, g + 12));
    out += format(
        "<polygon points=\"%.1f,%.1f %.1f,%.1f %.1f,%.1f\" fill=\"%s\" stroke=\"%s\" "
        "stroke-width=\"%s\"/>\n",
        sx(mesh.positions[tri[0]]), sy(mesh.positions[tri[0]]), sx(mesh.positions[tri[1]]),
        sy(mesh.positions[tri[1]]), sx(mesh.positions[tri[2]]), sy(mesh.positions[tri[2]]),
        fill.c_str(), edge != nullptr ? edge : fill.c_str(), edge != nullptr ? "0.4" : "0.6");
  }
  if (classes != nullptr) out += class_legend(*classes, height - 8.0, margin);
  out += "</svg>\n";
  return out;
}

void write_svg_file(const std::filesystem::path& path, const std::string& svg) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(ErrorCode::CannotCreateOutput, path.string() + ": cannot create the file");
  out << svg;
  out.close();
  if (!out) throw Error(ErrorCode::Io, path.string() + ": write error");
}

}  // namespace bluenoise
