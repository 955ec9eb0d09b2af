#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <vector>

#include "voxrig/core/error.hpp"
#include "voxrig/core/text.hpp"
#include "voxrig/core/timings.hpp"
#include "voxrig/showcase/report.hpp"
#include "voxrig/regrow/reconstruct.hpp"
#include "voxrig/render/render.hpp"
#include "voxrig/skeleton/thinness.hpp"
#include "voxrig/tree/skeleton_tree.hpp"

namespace voxrig {

namespace {

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '&': o += "&amp;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string num(double v, int prec = 4) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*g", prec, v);
  return b;
}

std::string img_tag(const Image& img, const std::string& caption) {
  return "<figure><img alt=\"" + esc(caption) + "\" src=\"data:image/png;base64," + base64(encode_png(img)) +
         "\"><figcaption>" + esc(caption) + "</figcaption></figure>\n";
}

std::string row(const std::string& k, const std::string& v) {
  return "<tr><th>" + esc(k) + "</th><td>" + esc(v) + "</td></tr>\n";
}

std::string quality_row(const std::string& name, std::size_t nodes, const Quality& q) {
  return "<tr><td>" + esc(name) + "</td><td>" + std::to_string(nodes) + "</td><td>" + std::to_string(q.object) +
         "</td><td>" + std::to_string(q.rebuilt) + "</td><td>" + std::to_string(q.missing) + "</td><td>" +
         std::to_string(q.extra) + "</td><td>" + num(q.dice, 6) + "</td></tr>\n";
}

// One row of the thinness sweep: a TP and its plain and lossless skeletons' counts.
struct SweepRow {
  double tp;
  std::size_t plain, lossless;           // skeletal voxels
  std::size_t plain_missing, lossless_missing;
  double plain_dice, lossless_dice;
};

// The object against the regrowth of a skeleton's balls.
Quality regrowth_quality(const Mask& mask, const Skeleton& s, Progress& progress) {
  std::vector<Ball> b;
  b.reserve(s.voxels.size());
  for (const auto& v : s.voxels) b.push_back({Vec3(v.voxel[0], v.voxel[1], v.voxel[2]), double(v.dt)});
  return compare(mask, regrow(mask.geometry(), b, {}, progress));
}

std::vector<SweepRow> thinness_sweep(const Mask& mask, const ChamferField& f, Progress& progress) {
  std::vector<SweepRow> rows;
  auto regrown = [&](const Skeleton& s) { return regrowth_quality(mask, s, progress); };
  for (int i = 0; i <= 16; ++i) {
    progress.check();
    const double tp = std::min(0.25 * i, kMaxThinness - 0.01);
    const Skeleton p = extract_skeleton(f, {.thinness = tp}, progress);
    const Skeleton l = extract_skeleton(f, {.thinness = tp, .lossless = true}, progress);
    const Quality qp = regrown(p), ql = regrown(l);
    rows.push_back({tp, p.voxels.size(), l.voxels.size(), qp.missing, ql.missing, qp.dice, ql.dice});
  }
  return rows;
}

// The sweep as two inline SVG charts: skeletal and missing voxels (log scale), and Dice.
std::string sweep_svg(const std::vector<SweepRow>& rows, std::size_t object, double chosen) {
  const double W = 460, H = 300, L = 62, R = 16, T = 30, B = 44;
  const double tmax = 4.1;
  auto X = [&](double tp) { return L + (W - L - R) * tp / tmax; };
  std::ostringstream o;
  auto frame = [&](const std::string& title, const std::string& ylabel) {
    o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << W << "\" height=\"" << H << "\" viewBox=\"0 0 " << W
      << " " << H << "\" font-family=\"system-ui,sans-serif\" font-size=\"11\" role=\"img\" aria-label=\"" << esc(title)
      << "\">\n<rect width=\"100%\" height=\"100%\" fill=\"#1b1e23\" rx=\"4\"/>\n"
      << "<text x=\"" << L << "\" y=\"18\" fill=\"#e6e6e6\" font-size=\"12\">" << esc(title) << "</text>\n";
    for (double tp = 0; tp <= 4.0 + 1e-9; tp += 0.5)
      o << "<line x1=\"" << X(tp) << "\" x2=\"" << X(tp) << "\" y1=\"" << T << "\" y2=\"" << H - B
        << "\" stroke=\"#2c2f36\"/><text x=\"" << X(tp) << "\" y=\"" << H - B + 14
        << "\" fill=\"#9aa4b2\" text-anchor=\"middle\">" << num(tp, 2) << "</text>\n";
    o << "<text x=\"" << (L + W - R) / 2 << "\" y=\"" << H - 10 << "\" fill=\"#9aa4b2\" text-anchor=\"middle\">thinness TP (chamfer units)</text>\n"
      << "<text transform=\"translate(14," << (T + H - B) / 2 << ") rotate(-90)\" fill=\"#9aa4b2\" text-anchor=\"middle\">"
      << esc(ylabel) << "</text>\n"
      << "<line x1=\"" << X(chosen) << "\" x2=\"" << X(chosen) << "\" y1=\"" << T << "\" y2=\"" << H - B
      << "\" stroke=\"#f2b632\" stroke-dasharray=\"3 3\"/>\n";
  };
  auto line = [&](auto Y, auto value, const char* colour, bool dashed, const std::string& label, int slot) {
    o << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\""
      << (dashed ? " stroke-dasharray=\"6 3\"" : "") << " points=\"";
    for (const auto& r : rows)
      if (const auto y = Y(value(r))) o << X(r.tp) << "," << *y << " ";
    // The legend in the lower left, where neither chart draws (few missing voxels at low TP,
    // Dice near 1).
    const double ly = H - B - 10 - 14 * (3 - slot);
    o << "\"/>\n<line x1=\"" << L + 10 << "\" x2=\"" << L + 32 << "\" y1=\"" << ly << "\" y2=\"" << ly << "\" stroke=\""
      << colour << "\" stroke-width=\"2\"" << (dashed ? " stroke-dasharray=\"6 3\"" : "") << "/><text x=\"" << L + 37
      << "\" y=\"" << ly + 4 << "\" fill=\"#cfd5dd\">" << esc(label) << "</text>\n";
  };
  // Counts, log scale from 1 to the object's voxels (0 is not drawn).
  const double top = std::log10(std::max<double>(double(object), 10));
  auto Ylog = [&](double v) -> std::optional<double> {
    if (v < 1) return std::nullopt;
    return T + (H - B - T) * (1 - std::log10(v) / top);
  };
  frame("Skeletal and missing voxels against TP", "voxels (log scale)");
  for (int e = 0; e <= int(top); ++e)
    o << "<text x=\"" << L - 6 << "\" y=\"" << *Ylog(std::pow(10.0, e)) + 4 << "\" fill=\"#9aa4b2\" text-anchor=\"end\">1e" << e
      << "</text>\n";
  line(Ylog, [](const SweepRow& r) { return double(r.plain); }, "#5ec962", false, "skeletal, plain", 0);
  line(Ylog, [](const SweepRow& r) { return double(r.lossless); }, "#5ec962", true, "skeletal, lossless", 1);
  line(Ylog, [](const SweepRow& r) { return double(r.plain_missing); }, "#ff7a45", false, "missing, plain", 2);
  line(Ylog, [](const SweepRow& r) { return double(r.lossless_missing); }, "#ff7a45", true, "missing, lossless", 3);
  o << "</svg>\n";
  // Dice, on [min, 1].
  double lo = 1;
  for (const auto& r : rows) lo = std::min({lo, r.plain_dice, r.lossless_dice});
  lo = std::floor(lo * 10) / 10;
  if (lo >= 1) lo = 0.9;
  auto Yd = [&](double v) -> std::optional<double> { return T + (H - B - T) * (1 - (v - lo) / (1 - lo)); };
  frame("Regrowth Dice against TP", "Dice");
  for (int k = 0; k <= 4; ++k) {
    const double v = lo + (1 - lo) * k / 4;
    o << "<text x=\"" << L - 6 << "\" y=\"" << *Yd(v) + 4 << "\" fill=\"#9aa4b2\" text-anchor=\"end\">" << num(v, 3) << "</text>\n";
  }
  line(Yd, [](const SweepRow& r) { return r.plain_dice; }, "#7aa2ff", false, "plain", 0);
  line(Yd, [](const SweepRow& r) { return r.lossless_dice; }, "#7aa2ff", true, "lossless", 1);
  o << "</svg>\n";
  return o.str();
}

}  // namespace

std::string make_report(const AnyGrid& volume, const std::string& name, const ReportOptions& opt,
                        Progress& progress) {
  opt.skeleton.validate();
  opt.tree.validate();
  Timings t;
  const Geometry& g = geometry_of(volume);
  const auto range = value_range(volume);
  const Mask mask = t.time("segment", [&] { return segment(volume, opt.rule); });
  const ChamferField f = t.time("distance", [&] { return chamfer345_field(mask, {}, progress); });
  if (f.d.empty()) throw InvalidData("'" + name + "': the object is empty");
  const ResolvedSkeleton r = opt.skeleton.resolve(metric_of(f));
  ResolvedSkeleton rl = r;
  rl.lossless = true;
  const double tp = r.thinness;
  const Skeleton s = t.time("skeleton", [&] { return extract_skeleton(f, r, progress); });
  if (s.voxels.empty()) throw InvalidData("no skeletal voxel at this thinness: lower it");
  const SkeletonTree tree = t.time("tree", [&] { return build_skeleton_tree(s, opt.tree, progress); });
  const Mask rebuilt = t.time("regrow", [&] { return reconstruct(tree, {}, progress); });
  const Skeleton sl = extract_skeleton(f, rl, progress);
  const Quality q_tp = compare(mask, rebuilt), q_ll = regrowth_quality(mask, sl, progress);
  const std::vector<SweepRow> sweep = t.time("sweep", [&] { return thinness_sweep(mask, f, progress); });
  const std::size_t objects = s.object_voxels;

  RenderOptions ro;
  ro.width = ro.height = opt.image;
  const VolumeRenderer vr{AnyGrid(mask), RenderMode::shaded};
  const Image im_volume = t.time("render", [&] { return vr.render(ro, progress); });
  ro.skeleton = &tree;
  ro.overlay_edges = false;
  const Image im_skel = t.time("render", [&] { return vr.render(ro, progress); });
  ro.overlay_edges = true;
  ro.surface_opacity = 0.18;
  const Image im_tree = t.time("render", [&] { return vr.render(ro, progress); });
  RenderOptions rr;
  rr.width = rr.height = opt.image;
  const VolumeRenderer vrr{AnyGrid(rebuilt), RenderMode::shaded};
  const Image im_rebuilt = t.time("render", [&] { return vrr.render(rr, progress); });
  const bool grey = !(range[0] >= 0 && range[1] <= 1);
  Image im_dvr;
  if (grey) {
    RenderOptions rd;
    rd.mode = RenderMode::dvr;
    rd.width = rd.height = opt.image;
    im_dvr = t.time("render", [&] { return render(volume, rd, progress); });
  }

  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" << esc(opt.title) << " - "
    << esc(name) << "</title>\n<style>\n"
    << "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:2em auto;max-width:1400px;"
       "background:#15171b;color:#e6e6e6;padding:0 1em}\n"
    << "h1{font-weight:600}h2{margin-top:1.6em;border-bottom:1px solid #333;padding-bottom:.2em}\n"
    << "table{border-collapse:collapse;margin:.5em 0}th,td{padding:.25em .8em;border-bottom:1px solid #2c2f36;"
       "text-align:left}th{color:#9aa4b2;font-weight:500}\n"
    << ".pics{display:flex;flex-wrap:wrap;gap:1em}figure{margin:0}figure img{display:block;border-radius:4px}"
       "figcaption{color:#9aa4b2;font-size:.9em;margin-top:.3em}\n"
    << "code{background:#22252b;padding:.1em .3em;border-radius:3px}\n</style></head><body>\n";
  h << "<h1>" << esc(opt.title) << "</h1>\n<p><code>" << esc(name) << "</code> &mdash; thinness " << num(tp)
    << ", alpha " << num(opt.tree.alpha) << ". Method: Gagvani, Kenchammana-Hosekote &amp; Silver, "
    << "<em>Volume Animation using the Skeleton Tree</em> (IEEE VolVis 1998).</p>\n";
  h << "<h2>Volume</h2>\n<table>\n"
    << row("dimensions", std::to_string(g.dims[0]) + " x " + std::to_string(g.dims[1]) + " x " + std::to_string(g.dims[2]))
    << row("spacing (mm)", num(g.spacing[0]) + ", " + num(g.spacing[1]) + ", " + num(g.spacing[2]))
    << row("origin (mm)", num(g.origin[0]) + ", " + num(g.origin[1]) + ", " + num(g.origin[2]))
    << row("voxel type", std::string(to_string(type_of(volume))))
    << row("value range", num(range[0]) + " .. " + num(range[1]))
    << row("object voxels", std::to_string(objects))
    << row("skeletal voxels", std::to_string(s.voxels.size()) + " (" + num(100.0 * double(s.voxels.size()) / double(objects), 3) + "% of the object)")
    << row("tree", std::to_string(tree.nodes.size()) + " nodes, " + std::to_string(tree.components()) +
                       " component(s), total weight " + num(tree.total_weight, 6))
    << "</table>\n";
  h << "<h2>Pictures</h2>\n<div class=\"pics\">\n"
    << img_tag(im_volume, "the object (shaded iso-surface)")
    << img_tag(im_skel, "skeletal voxels, coloured by radius")
    << img_tag(im_tree, "the skeleton tree (joints ringed)")
    << img_tag(im_rebuilt, "regrown from the skeleton");
  if (grey) h << img_tag(im_dvr, "direct volume rendering of the grey values");
  h << "</div>\n";
  h << "<h2>Regrowth quality</h2>\n<table><tr><th>skeleton</th><th>balls</th><th>object</th><th>rebuilt</th>"
       "<th>missing</th><th>extra</th><th>Dice</th></tr>\n"
    << quality_row("thinness " + num(tp), s.voxels.size(), q_tp)
    << quality_row("lossless (thinness + centres of maximal balls)", sl.voxels.size(), q_ll) << "</table>\n";
  h << "<h2>Thinness sweep</h2>\n<p>The skeletons the thinness parameter gives, from the thickest (TP 0) to the "
       "thinnest: how many skeletal voxels each keeps, how many object voxels its balls miss, and the Dice overlap of "
       "its regrowth with the object, for the plain skeleton and the lossless one (which adds the centres of maximal "
       "balls, so it misses none). The dashed yellow line is this report's TP; <code>voxrig edit</code> shows the same "
       "as a slider.</p>\n<div class=\"pics\">\n"
    << sweep_svg(sweep, objects, tp) << "</div>\n<details><summary>the numbers</summary><table><tr><th>TP</th>"
       "<th>skeletal</th><th>missing</th><th>Dice</th><th>lossless skeletal</th><th>missing</th><th>Dice</th></tr>\n";
  for (const auto& r : sweep)
    h << "<tr><td>" << num(r.tp, 3) << "</td><td>" << r.plain << "</td><td>" << r.plain_missing << "</td><td>"
      << num(r.plain_dice, 6) << "</td><td>" << r.lossless << "</td><td>" << r.lossless_missing << "</td><td>"
      << num(r.lossless_dice, 6) << "</td></tr>\n";
  h << "</table></details>\n";
  h << "<h2>Stage timings</h2>\n<table>\n";
  // Measured times differ run to run: they are the only cells marked class="timing".
  auto timing_row = [](const std::string& k, double sec) {
    return "<tr><th>" + esc(k) + "</th><td class=\"timing\">" + num(sec * 1e3, 4) + " ms</td></tr>\n";
  };
  for (const auto& [stage, sec] : t.items()) h << timing_row(stage, sec);
  h << timing_row("total", t.total()) << "</table>\n";
  h << "<p style=\"color:#6b7280\">Written by voxrig.</p>\n</body></html>\n";
  return h.str();
}

}  // namespace voxrig
