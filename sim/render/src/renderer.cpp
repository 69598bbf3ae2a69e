#include "magpie/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif
// AVX2 kernels are compiled with a target attribute (no -mavx2 for the translation unit, so no
// AVX2 instruction leaks into code that runs before the CPU check) and picked at run time.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#define MAGPIE_RENDER_AVX2 1
#endif

namespace magpie {
namespace sim {
namespace {

bool CpuHasAvx2() {
#if defined(MAGPIE_RENDER_AVX2)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2");
#else
  return false;
#endif
}

bool CpuHasVbmi() {
#if defined(MAGPIE_RENDER_AVX2)
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512vbmi");
#else
  return false;
#endif
}

// ---- Colour table -----------------------------------------------------------------------------
const std::vector<NamedColor> kColorTable = {
    // Challenge objects (MBZIRC 2017 Challenge 3 colours).
    {"red", 0.80, 0.08, 0.08},
    {"green", 0.10, 0.55, 0.15},
    {"blue", 0.08, 0.20, 0.70},
    {"yellow", 0.90, 0.80, 0.08},
    {"orange", 0.95, 0.45, 0.05},
    // Neutral distractors and parts.
    {"white", 0.92, 0.92, 0.92},
    {"light_grey", 0.70, 0.70, 0.70},
    {"grey", 0.50, 0.50, 0.50},
    {"dark_grey", 0.22, 0.22, 0.22},
    {"black", 0.04, 0.04, 0.04},
    {"metal", 0.58, 0.58, 0.60},
    {"brown", 0.40, 0.26, 0.14},
    // Grounds and background.
    {"sand", 0.74, 0.64, 0.46},
    {"asphalt", 0.27, 0.27, 0.29},
    {"grass", 0.22, 0.40, 0.14},
    {"concrete", 0.60, 0.59, 0.56},
    {"sky", 0.75, 0.82, 0.92},
};

// ---- Deterministic random numbers (same on every platform) ------------------------------------
uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

class Rng {
public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    state_ += 0x9E3779B97F4A7C15ull;
    return SplitMix64(state_);
  }
  double Uniform() { return (Next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
  double Gaussian() {                                                       // Box-Muller
    const double u1 = 1.0 - Uniform();
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

private:
  uint64_t state_;
};

// ---- Ray map cache ----------------------------------------------------------------------------
// Undistorted normalized ray (x, y) of every pixel centre, computed once per camera model.
struct RayMap {
  CameraModel camera;
  std::vector<float> xy;  // 2 floats per pixel, row-major
};

std::shared_ptr<const RayMap> BuildRayMap(const CameraModel& cam) {
  auto map = std::make_shared<RayMap>();
  map->camera = cam;
  map->xy.resize(2ull * cam.width * cam.height);
  for (int v = 0; v < cam.height; ++v) {
    Eigen::Vector2d guess(0.0, 0.0);
    for (int u = 0; u < cam.width; ++u) {
      const Eigen::Vector2d xy_d((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy);
      // Newton from the neighbour's solution (the first pixel of a row starts from CameraModel).
      Eigen::Vector2d xy = u == 0 ? cam.Undistort(xy_d) : guess;
      if (u > 0) {
        const auto& d = cam.d;
        for (int iter = 0; iter < 20; ++iter) {
          const double x = xy.x();
          const double y = xy.y();
          const double r2 = x * x + y * y;
          const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
          const double dradial = d[0] + r2 * (2.0 * d[1] + r2 * 3.0 * d[4]);
          const Eigen::Vector2d f = cam.Distort(xy) - xy_d;
          const double j00 = radial + 2.0 * x * x * dradial + 2.0 * d[2] * y + 6.0 * d[3] * x;
          const double j01 = 2.0 * x * y * dradial + 2.0 * d[2] * x + 2.0 * d[3] * y;
          const double j11 = radial + 2.0 * y * y * dradial + 6.0 * d[2] * y + 2.0 * d[3] * x;
          const double det = j00 * j11 - j01 * j01;
          const Eigen::Vector2d step((j11 * f.x() - j01 * f.y()) / det,
                                     (j00 * f.y() - j01 * f.x()) / det);
          xy -= step;
          if (step.squaredNorm() < 1e-26) break;
        }
      }
      guess = xy;
      const size_t i = 2ull * (static_cast<size_t>(v) * cam.width + u);
      map->xy[i] = static_cast<float>(xy.x());
      map->xy[i + 1] = static_cast<float>(xy.y());
    }
  }
  return map;
}

std::shared_ptr<const RayMap> GetRayMap(const CameraModel& cam) {
  static std::mutex mutex;
  static std::vector<std::weak_ptr<const RayMap>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  for (auto it = cache.begin(); it != cache.end();) {
    if (auto map = it->lock()) {
      if (map->camera == cam) return map;
      ++it;
    } else {
      it = cache.erase(it);
    }
  }
  auto map = BuildRayMap(cam);
  cache.push_back(map);
  return map;
}

// ---- Procedural ground texture ----------------------------------------------------------------
uint32_t PackRgb(double r, double g, double b) {
  auto q = [](double x) {
    return static_cast<uint32_t>(std::clamp(std::lround(x * 255.0), 0l, 255l));
  };
  return q(r) | (q(g) << 8) | (q(b) << 16);
}

// The ground texture: 8-bit palette indices (a quarter of the cache footprint of RGB texels,
// which is what the per-pixel fetch is bound by) and a 256-entry palette. Entries
// 0..kRampSize-1 are the base colour at luminance factors m_lo..m_hi, then pebble colours, then
// the sky and the mean ground colour (for pixels that need them).
constexpr int kRampSize = 190;
constexpr int kSkyEntry = 254;
constexpr int kMeanEntry = 255;

struct GroundTexture {
  std::vector<uint32_t> palette;             // 256 packed RGB (byte 0 = R)
  std::vector<std::vector<uint8_t>> levels;  // mip level L: (n >> L)^2 indices
  double m_lo = 1.0;
  double m_hi = 1.0;
  int RampIndex(double m) const {
    if (m_hi <= m_lo) return 0;
    const double f = (m - m_lo) / (m_hi - m_lo) * (kRampSize - 1) + 0.5;
    return static_cast<int>(std::clamp(f, 0.0, kRampSize - 1.0));
  }
};

// Periodic multi-octave value noise plus grain and pebbles: a sand/asphalt-like luminance
// around the base colour, n x n texels (n a power of two), with `levels` mip levels.
GroundTexture MakeGroundTexture(int n, int num_levels, const Eigen::Vector3d& albedo,
                                double contrast, uint64_t seed) {
  Rng rng(SplitMix64(seed ^ 0x5A17D5EEDull));
  std::vector<float> lum(static_cast<size_t>(n) * n, 0.0f);
  // Octaves from coarse mottling (n/4 texels) to 2-texel grain; amplitude ~ period^0.12.
  // Each octave's lattice is shifted by a random offset so lattice points do not line up into a
  // visible grid.
  for (int period = n / 4; period >= 2; period /= 2) {
    const int cells = n / period;
    std::vector<float> lattice(static_cast<size_t>(cells) * cells);
    for (auto& x : lattice) x = static_cast<float>(2.0 * rng.Uniform() - 1.0);
    const double amp = std::pow(period / 2.0, 0.12);
    const int shift_x = static_cast<int>(rng.Next() % static_cast<uint64_t>(n));
    const int shift_y = static_cast<int>(rng.Next() % static_cast<uint64_t>(n));
    // Lattice cell and smoothstep weight of every column (the same for rows).
    std::vector<int> c0(2 * n);  // columns [0, n), then rows [n, 2n)
    std::vector<int> c1(2 * n);
    std::vector<float> f(2 * n);
    for (int i = 0; i < 2 * n; ++i) {
      const int x = (i % n + (i < n ? shift_x : shift_y)) % n;
      const int ix = x / period;
      const double fx = static_cast<double>(x - ix * period) / period;
      c0[i] = ix % cells;
      c1[i] = (ix + 1) % cells;
      f[i] = static_cast<float>(fx * fx * (3.0 - 2.0 * fx));
    }
    const auto famp = static_cast<float>(amp);
    for (int y = 0; y < n; ++y) {
      const float* row0 = lattice.data() + static_cast<size_t>(c0[n + y]) * cells;
      const float* row1 = lattice.data() + static_cast<size_t>(c1[n + y]) * cells;
      const float fy = f[n + y];
      float* out = lum.data() + static_cast<size_t>(y) * n;
      for (int x = 0; x < n; ++x) {
        const float a = row0[c0[x]] + f[x] * (row0[c1[x]] - row0[c0[x]]);
        const float b = row1[c0[x]] + f[x] * (row1[c1[x]] - row1[c0[x]]);
        out[x] += famp * (a + fy * (b - a));
      }
    }
  }
  // Per-texel grain.
  const double grain = 0.6;
  // Approximately Gaussian (sum of four 16-bit uniforms, unit variance): one draw per texel.
  for (auto& l : lum) {
    const uint64_t r = rng.Next();
    const double sum = static_cast<double>((r & 0xFFFF) + ((r >> 16) & 0xFFFF) +
                                           ((r >> 32) & 0xFFFF) + (r >> 48)) /
                       65536.0;
    l += static_cast<float>(grain * (sum - 2.0) * 1.7320508075688772);
  }
  // Normalize to the requested relative std (measured, not estimated).
  double mean = 0.0;
  for (float l : lum) mean += l;
  mean /= static_cast<double>(lum.size());
  double sq = 0.0;
  for (float& l : lum) {
    l = static_cast<float>(l - mean);
    sq += static_cast<double>(l) * l;
  }
  const double scale = contrast / std::max(1e-12, std::sqrt(sq / static_cast<double>(lum.size())));

  GroundTexture tex;
  tex.m_lo = std::max(0.0, 1.0 - 3.5 * contrast);
  tex.m_hi = 1.0 + 3.5 * contrast;
  tex.palette.resize(256);
  std::vector<Eigen::Vector3d> pal(256);
  for (int i = 0; i < kRampSize; ++i) {
    const double m = tex.m_lo + (tex.m_hi - tex.m_lo) * i / (kRampSize - 1.0);
    pal[i] = albedo * m;
  }
  for (int i = kRampSize; i < kSkyEntry; ++i) {
    // Pebble colours: own brightness, slight tint.
    const double bright = std::max(0.2, 1.0 + 0.8 * contrast * rng.Gaussian());
    const Eigen::Vector3d tint(1.0 + 0.15 * contrast * rng.Gaussian(), 1.0,
                               1.0 + 0.15 * contrast * rng.Gaussian());
    pal[i] = albedo.cwiseProduct(tint) * bright;
  }
  for (int i = 0; i < 256; ++i) tex.palette[i] = PackRgb(pal[i].x(), pal[i].y(), pal[i].z());

  std::vector<uint8_t> level0(lum.size());
  for (size_t i = 0; i < lum.size(); ++i) {
    level0[i] = static_cast<uint8_t>(tex.RampIndex(1.0 + scale * lum[i]));
  }
  // Pebbles: small round patches of one pebble colour.
  const int pebbles = contrast > 0.0 ? n * n / 400 : 0;
  for (int p = 0; p < pebbles; ++p) {
    const double px = rng.Uniform() * n;
    const double py = rng.Uniform() * n;
    const double radius = 0.7 + 1.8 * rng.Uniform();
    const auto entry = static_cast<uint8_t>(kRampSize + rng.Next() % (kSkyEntry - kRampSize));
    const int r = static_cast<int>(std::ceil(radius));
    for (int dy = -r; dy <= r; ++dy) {
      for (int dx = -r; dx <= r; ++dx) {
        const int x = static_cast<int>(px) + dx;
        const int y = static_cast<int>(py) + dy;
        const double ddx = x + 0.5 - px;
        const double ddy = y + 0.5 - py;
        if (ddx * ddx + ddy * ddy > radius * radius) continue;
        level0[static_cast<size_t>((y % n + n) % n) * n + (x % n + n) % n] = entry;
      }
    }
  }
  tex.levels.push_back(std::move(level0));
  // Mip levels: 2x2 average of the palette colours, mapped back onto the luminance ramp.
  const double albedo_sum = std::max(1e-9, albedo.sum());
  for (int l = 1; l < num_levels; ++l) {
    const int src_n = n >> (l - 1);
    const int m = src_n / 2;
    const std::vector<uint8_t>& src = tex.levels.back();
    std::vector<uint8_t> dst(static_cast<size_t>(m) * m);
    for (int y = 0; y < m; ++y) {
      for (int x = 0; x < m; ++x) {
        const Eigen::Vector3d c =
            pal[src[(2 * y) * src_n + 2 * x]] + pal[src[(2 * y) * src_n + 2 * x + 1]] +
            pal[src[(2 * y + 1) * src_n + 2 * x]] + pal[src[(2 * y + 1) * src_n + 2 * x + 1]];
        dst[static_cast<size_t>(y) * m + x] =
            static_cast<uint8_t>(tex.RampIndex(0.25 * c.sum() / albedo_sum));
      }
    }
    tex.levels.push_back(std::move(dst));
  }
  return tex;
}

// Texture levels are stored in 8x8-texel tiles (64 bytes, one cache line): a pixel row crossing
// the texture at any angle touches ~n/8 lines instead of up to n, so a row's texels stay in L1.
// Offset of texel (x, y), 0 <= x, y < n = 2^log2n, within its level (levels below 8 texels use
// one 8-wide tile).
inline uint32_t TiledOffset(uint32_t x, uint32_t y, int log2n) {
  const uint32_t m = (1u << log2n) - 1u;
  return (x & (m & 7u)) | ((x & (m & ~7u)) << 3) | ((y & (m & 7u)) << 3) |
         ((y & (m & ~7u)) << log2n);
}

// An object as its signed-distance pass sees it (camera frame C): plane normal n, n . c, centre
// c, in-plane axes e1, e2, and the outline's size.
struct SdObject {
  double n[3], nc, c[3], e1[3], e2[3];
  double radius, half_l, half_w, cos60, sin60;
  int kind;  // -1 disc, else Distractor::Kind
};

// Margin of the view cone outside which objects are culled [px]: a pixel's ray step grows
// towards the corners with barrel distortion, and an object's anti-aliased edge reaches half a
// pixel beyond it.
constexpr double kConeMarginPx = 16.0;

// ---- Geometry helpers -------------------------------------------------------------------------
// Nearest positive hit of the ray t * dir (origin at the camera) with a finite solid cylinder
// from a to b of radius r, including its end caps; sets *t_hit and the outward *normal.
bool RayHitCylinder(const Eigen::Vector3d& dir, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                    double r, double* t_hit, Eigen::Vector3d* normal) {
  const Eigen::Vector3d axis_full = b - a;
  const double len = axis_full.norm();
  if (len <= 0.0) return false;
  const Eigen::Vector3d axis = axis_full / len;
  double best = std::numeric_limits<double>::infinity();
  // Lateral surface: |(t d - a) x axis| = r.
  const Eigen::Vector3d d_perp = dir - dir.dot(axis) * axis;
  const Eigen::Vector3d a_perp = -a - (-a).dot(axis) * axis;
  const double qa = d_perp.squaredNorm();
  const double qb = 2.0 * d_perp.dot(a_perp);
  const double qc = a_perp.squaredNorm() - r * r;
  if (qa > 1e-18) {
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc >= 0.0) {
      const double sq = std::sqrt(disc);
      for (double t : {(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)}) {
        if (t <= 0.0 || t >= best) continue;
        const double h = (t * dir - a).dot(axis);
        if (h >= 0.0 && h <= len) {
          best = t;
          const Eigen::Vector3d p = t * dir - a;
          *normal = (p - p.dot(axis) * axis).normalized();
        }
      }
    }
  }
  // End caps.
  const double dn = dir.dot(axis);
  if (std::abs(dn) > 1e-12) {
    for (int cap = 0; cap < 2; ++cap) {
      const Eigen::Vector3d& c = cap == 0 ? a : b;
      const double t = c.dot(axis) / dn;
      if (t <= 0.0 || t >= best) continue;
      if ((t * dir - c).squaredNorm() <= r * r) {
        best = t;
        *normal = cap == 0 ? -axis : axis;
      }
    }
  }
  if (!std::isfinite(best)) return false;
  *t_hit = best;
  return true;
}

struct PixelBox {
  int u0 = 0, v0 = 0, u1 = -1, v1 = -1;  // inclusive
  bool Empty() const { return u1 < u0 || v1 < v0; }
};

// Bounding box (clipped to the image, with margin) of projected sample points; the full image
// when some point cannot be projected but others can; empty when none can.
PixelBox BoxOfPoints(const CameraModel& cam, const std::vector<Eigen::Vector3d>& pts_C,
                     int margin) {
  double umin = std::numeric_limits<double>::infinity();
  double vmin = umin;
  double umax = -umin;
  double vmax = -umin;
  int ok = 0;
  for (const auto& p : pts_C) {
    const auto uv = cam.Project(p);
    if (!uv) continue;
    ++ok;
    umin = std::min(umin, uv->x());
    umax = std::max(umax, uv->x());
    vmin = std::min(vmin, uv->y());
    vmax = std::max(vmax, uv->y());
  }
  PixelBox box;
  if (ok == 0) return box;
  if (ok < static_cast<int>(pts_C.size())) {
    box.u1 = cam.width - 1;
    box.v1 = cam.height - 1;
    return box;
  }
  // Entirely off the image: empty. Clamp in double before converting: a point just in front of
  // the camera projects to pixel coordinates far beyond int's range.
  if (umin > cam.width - 1.0 || vmin > cam.height - 1.0 || umax < 0.0 || vmax < 0.0) return box;
  box.u0 = static_cast<int>(std::clamp(std::floor(umin) - margin, 0.0, cam.width - 1.0));
  box.v0 = static_cast<int>(std::clamp(std::floor(vmin) - margin, 0.0, cam.height - 1.0));
  box.u1 = static_cast<int>(std::clamp(std::ceil(umax) + margin, 0.0, cam.width - 1.0));
  box.v1 = static_cast<int>(std::clamp(std::ceil(vmax) + margin, 0.0, cam.height - 1.0));
  return box;
}

bool Finite(const Eigen::Vector3d& v) { return v.allFinite(); }

// The gripper's image at one shaft retraction: fully covered pixels as row spans of 8-bit
// shaded reflectance (drawn with the ground, before shading), a mask of them (objects behind
// the gripper are hidden there) and the partially covered edge pixels (blended last).
struct GripperPixel {
  int u, v;
  float coverage;
  float rgb[3];  // 255 * shaded reflectance
};
struct GripperSpan {
  int u0, u1;
  size_t rgb_offset;
};
struct GripperImage {
  std::vector<GripperSpan> spans;
  std::vector<int> row_begin;  // h + 1 entries into spans
  std::vector<uint8_t> rgb;
  std::vector<uint8_t> mask;  // w * h, 1 where the gripper covers the pixel fully
  std::vector<GripperPixel> edges;
};

// Coverage from ray casts against the two cylinders: rays through all pixel corners first; a
// pixel whose four corners agree (same part or all miss) is taken as fully covered (or empty),
// the others get 4x4 supersampling. Features thinner than a pixel could be missed; the
// gripper's parts are tens of pixels wide.
std::unique_ptr<GripperImage> BuildGripperImage(const CameraModel& camera, const RayMap& rays,
                                                const GripperGeometry& g, double retraction_m) {
  const int w = camera.width;
  const int h = camera.height;
  auto img = std::make_unique<GripperImage>();
  img->mask.assign(static_cast<size_t>(w) * h, 0);
  img->row_begin.assign(h + 1, 0);
  const Eigen::Vector3d axis = g.axis_C.normalized();
  const Eigen::Vector3d face = g.magnet_face_C - retraction_m * axis;
  const Eigen::Vector3d mag_top = face - g.magnet_height_m * axis;
  const Eigen::Vector3d shaft_top = mag_top - g.shaft_length_m * axis;
  const Eigen::Vector3d e1 = axis.unitOrthogonal();
  const Eigen::Vector3d e2 = axis.cross(e1);
  std::vector<Eigen::Vector3d> pts;
  auto ring = [&](const Eigen::Vector3d& c, double r) {
    for (int k = 0; k < 64; ++k) {
      const double a = 2.0 * M_PI * k / 64.0;
      const Eigen::Vector3d p = c + r * (std::cos(a) * e1 + std::sin(a) * e2);
      // Points behind (or at) the camera cannot be projected; the box uses the visible part.
      if (p.z() > 1e-3) pts.push_back(p);
    }
  };
  ring(shaft_top, g.shaft_radius_m);
  ring(mag_top, g.shaft_radius_m);
  ring(mag_top, g.magnet_radius_m);
  ring(face, g.magnet_radius_m);
  const PixelBox box = BoxOfPoints(camera, pts, 2);
  if (box.Empty()) return img;
  Eigen::Vector3d shaft_rgb;
  Eigen::Vector3d magnet_rgb;
  LookupColor(g.shaft_color, &shaft_rgb);
  LookupColor(g.magnet_color, &magnet_rgb);
  const float* xy = rays.xy.data();
  auto ray_at = [&](double u, double v) {
    // Bilinear interpolation of the ray map (rays are smooth at the sub-pixel scale).
    const double uc = std::clamp(u, 0.0, w - 1.0);
    const double vc = std::clamp(v, 0.0, h - 1.0);
    const int u0 = std::min(static_cast<int>(uc), w - 2);
    const int v0 = std::min(static_cast<int>(vc), h - 2);
    const double fu = uc - u0;
    const double fv = vc - v0;
    Eigen::Vector3d r(0.0, 0.0, 1.0);
    for (int c = 0; c < 2; ++c) {
      const double a = xy[2 * (v0 * w + u0) + c];
      const double b = xy[2 * (v0 * w + u0 + 1) + c];
      const double cc = xy[2 * ((v0 + 1) * w + u0) + c];
      const double dd = xy[2 * ((v0 + 1) * w + u0 + 1) + c];
      r[c] = (1 - fv) * ((1 - fu) * a + fu * b) + fv * ((1 - fu) * cc + fu * dd);
    }
    return r;
  };
  // Which part a ray hits (0 none, 1 shaft, 2 magnet) and the shaded colour there.
  auto cast = [&](const Eigen::Vector3d& dir, Eigen::Vector3d* color) {
    double t_shaft = 0.0;
    double t_mag = 0.0;
    Eigen::Vector3d n_shaft;
    Eigen::Vector3d n_mag;
    const bool hs = RayHitCylinder(dir, shaft_top, mag_top, g.shaft_radius_m, &t_shaft, &n_shaft);
    const bool hm = RayHitCylinder(dir, mag_top, face, g.magnet_radius_m, &t_mag, &n_mag);
    if (!hs && !hm) return 0;
    const bool shaft = hs && (!hm || t_shaft < t_mag);
    const Eigen::Vector3d& n = shaft ? n_shaft : n_mag;
    // Simple shading: surfaces facing the camera are brighter.
    const double shade = 0.45 + 0.55 * std::abs(n.dot(dir.normalized()));
    *color = shade * (shaft ? shaft_rgb : magnet_rgb);
    return shaft ? 1 : 2;
  };
  const int bw = box.u1 - box.u0 + 1;
  const int bh = box.v1 - box.v0 + 1;
  std::vector<uint8_t> corner(static_cast<size_t>(bw + 1) * (bh + 1));
  Eigen::Vector3d unused;
  for (int y = 0; y <= bh; ++y) {
    for (int x = 0; x <= bw; ++x) {
      corner[static_cast<size_t>(y) * (bw + 1) + x] =
          static_cast<uint8_t>(cast(ray_at(box.u0 + x - 0.5, box.v0 + y - 0.5), &unused));
    }
  }
  std::vector<GripperPixel> all;
  for (int v = box.v0; v <= box.v1; ++v) {
    for (int u = box.u0; u <= box.u1; ++u) {
      const size_t c0 = static_cast<size_t>(v - box.v0) * (bw + 1) + (u - box.u0);
      const uint8_t a = corner[c0];
      const bool uniform =
          corner[c0 + 1] == a && corner[c0 + bw + 1] == a && corner[c0 + bw + 2] == a;
      GripperPixel px;
      px.u = u;
      px.v = v;
      if (uniform) {
        if (a == 0) continue;
        Eigen::Vector3d color;
        if (!cast(ray_at(u, v), &color)) continue;
        px.coverage = 1.0f;
        for (int c = 0; c < 3; ++c) px.rgb[c] = static_cast<float>(255.0 * color[c]);
        all.push_back(px);
        continue;
      }
      int hits = 0;
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      for (int sy = 0; sy < 4; ++sy) {
        for (int sx = 0; sx < 4; ++sx) {
          Eigen::Vector3d color;
          if (cast(ray_at(u + (sx + 0.5) / 4.0 - 0.5, v + (sy + 0.5) / 4.0 - 0.5), &color)) {
            sum += color;
            ++hits;
          }
        }
      }
      if (hits == 0) continue;
      px.coverage = hits / 16.0f;
      for (int c = 0; c < 3; ++c) px.rgb[c] = static_cast<float>(255.0 * sum[c] / hits);
      all.push_back(px);
    }
  }
  // Split into full pixels (row spans) and edge pixels; `all` is sorted by row, then column.
  size_t i = 0;
  for (int v = 0; v < h; ++v) {
    img->row_begin[v] = static_cast<int>(img->spans.size());
    for (; i < all.size() && all[i].v == v; ++i) {
      const GripperPixel& px = all[i];
      if (px.coverage < 1.0f) {
        img->edges.push_back(px);
        continue;
      }
      if (img->row_begin[v] < static_cast<int>(img->spans.size()) && img->spans.back().u1 == px.u) {
        ++img->spans.back().u1;
      } else {
        img->spans.push_back({px.u, px.u + 1, img->rgb.size()});
      }
      for (int c = 0; c < 3; ++c) {
        img->rgb.push_back(static_cast<uint8_t>(std::clamp(px.rgb[c], 0.0f, 255.0f) + 0.5f));
      }
      img->mask[static_cast<size_t>(v) * w + px.u] = 1;
    }
  }
  img->row_begin[h] = static_cast<int>(img->spans.size());
  return img;
}

}  // namespace

// ---- Public helpers ---------------------------------------------------------------------------
const std::vector<NamedColor>& ColorTable() { return kColorTable; }

bool LookupColor(const std::string& name, Eigen::Vector3d* rgb) {
  for (const auto& c : kColorTable) {
    if (name == c.name) {
      *rgb = Eigen::Vector3d(c.r, c.g, c.b);
      return true;
    }
  }
  return false;
}

Distractor Distractor::Stripe(const Eigen::Vector3d& center_W, double length_m, double width_m,
                              double yaw_rad, const std::string& color) {
  Distractor d;
  d.kind = kStripe;
  d.center_W = center_W;
  d.size_m = length_m;
  d.aspect = length_m > 0.0 ? width_m / length_m : 0.0;
  d.yaw_rad = yaw_rad;
  d.color = color;
  return d;
}

namespace {

std::string ValidateDisc(const Disc& disc, size_t i) {
  std::ostringstream msg;
  Eigen::Vector3d rgb;
  if (!Finite(disc.center_W)) {
    msg << "discs[" << i << "].center_W is not finite";
  } else if (!std::isfinite(disc.diameter_m) || disc.diameter_m < 0.001 || disc.diameter_m > 10.0) {
    msg << "discs[" << i << "].diameter_m = " << disc.diameter_m << ", expected 0.001..10 m";
  } else if (!Finite(disc.normal_W) || disc.normal_W.norm() < 1e-9) {
    msg << "discs[" << i << "].normal_W must be finite and non-zero";
  } else if (!LookupColor(disc.color, &rgb)) {
    msg << "discs[" << i << "].color = \"" << disc.color << "\" is not in the colour table";
  }
  return msg.str();
}

std::string ValidateDistractor(const Distractor& d, size_t i) {
  std::ostringstream msg;
  Eigen::Vector3d rgb;
  if (d.kind < Distractor::kSquare || d.kind > Distractor::kStripe) {
    msg << "distractors[" << i << "].kind = " << static_cast<int>(d.kind)
        << ", expected kSquare, kRectangle, kTriangle or kStripe";
  } else if (!Finite(d.center_W)) {
    msg << "distractors[" << i << "].center_W is not finite";
  } else if (!std::isfinite(d.size_m) || d.size_m < 0.001 || d.size_m > 100.0) {
    msg << "distractors[" << i << "].size_m = " << d.size_m << ", expected 0.001..100 m";
  } else if ((d.kind == Distractor::kRectangle || d.kind == Distractor::kStripe) &&
             (!std::isfinite(d.aspect) || d.aspect < 0.001 || d.aspect > 1.0)) {
    msg << "distractors[" << i << "].aspect = " << d.aspect << ", expected 0.001..1";
  } else if (!std::isfinite(d.yaw_rad)) {
    msg << "distractors[" << i << "].yaw_rad is not finite";
  } else if (!LookupColor(d.color, &rgb)) {
    msg << "distractors[" << i << "].color = \"" << d.color << "\" is not in the colour table";
  }
  return msg.str();
}

}  // namespace

std::string ValidateScene(const Scene& scene) {
  for (size_t i = 0; i < scene.discs.size(); ++i) {
    std::string e = ValidateDisc(scene.discs[i], i);
    if (!e.empty()) return e;
  }
  for (size_t i = 0; i < scene.distractors.size(); ++i) {
    std::string e = ValidateDistractor(scene.distractors[i], i);
    if (!e.empty()) return e;
  }
  return "";
}

std::string RenderOptions::Validate() const {
  std::ostringstream msg;
  Eigen::Vector3d rgb;
  auto bad = [&msg](const char* field, double value, const char* range) {
    msg << "RenderOptions." << field << " = " << value << ", expected " << range;
  };
  if (!(vignetting_strength >= 0.0 && vignetting_strength <= 0.95)) {
    bad("vignetting_strength", vignetting_strength, "0..0.95");
  } else if (!(noise_sigma >= 0.0 && noise_sigma <= 40.0)) {
    bad("noise_sigma", noise_sigma, "0..40 (8-bit levels)");
  } else if (!(exposure_gain >= 0.05 && exposure_gain <= 8.0)) {
    bad("exposure_gain", exposure_gain, "0.05..8");
  } else if (!(ground_texel_m >= 0.0005 && ground_texel_m <= 1.0)) {
    bad("ground_texel_m", ground_texel_m, "0.0005..1 m");
  } else if (!(ground_contrast >= 0.0 && ground_contrast <= 1.0)) {
    bad("ground_contrast", ground_contrast, "0..1");
  } else if (!LookupColor(ground_color, &rgb)) {
    msg << "RenderOptions.ground_color = \"" << ground_color << "\" is not in the colour table";
  } else if (!LookupColor(sky_color, &rgb)) {
    msg << "RenderOptions.sky_color = \"" << sky_color << "\" is not in the colour table";
  } else if (max_simd < Simd::kSse2 || max_simd > Simd::kAvx512) {
    bad("max_simd", static_cast<double>(max_simd), "kSse2 (0), kAvx2 (1) or kAvx512 (2)");
  } else if (gripper_visible) {
    const GripperGeometry& g = gripper;
    if (!Finite(g.magnet_face_C) || !Finite(g.axis_C) || g.axis_C.norm() < 1e-9) {
      msg << "RenderOptions.gripper.magnet_face_C/axis_C must be finite, axis_C non-zero";
    } else if (!(g.shaft_length_m >= 0.001 && g.shaft_length_m <= 2.0)) {
      bad("gripper.shaft_length_m", g.shaft_length_m, "0.001..2 m");
    } else if (!(g.shaft_radius_m >= 0.001 && g.shaft_radius_m <= 0.5)) {
      bad("gripper.shaft_radius_m", g.shaft_radius_m, "0.001..0.5 m");
    } else if (!(g.magnet_radius_m >= 0.001 && g.magnet_radius_m <= 0.5)) {
      bad("gripper.magnet_radius_m", g.magnet_radius_m, "0.001..0.5 m");
    } else if (!(g.magnet_height_m >= 0.001 && g.magnet_height_m <= 0.5)) {
      bad("gripper.magnet_height_m", g.magnet_height_m, "0.001..0.5 m");
    } else if (!LookupColor(g.shaft_color, &rgb)) {
      msg << "RenderOptions.gripper.shaft_color = \"" << g.shaft_color
          << "\" is not in the colour table";
    } else if (!LookupColor(g.magnet_color, &rgb)) {
      msg << "RenderOptions.gripper.magnet_color = \"" << g.magnet_color
          << "\" is not in the colour table";
    }
  }
  return msg.str();
}

// ---- Renderer implementation ------------------------------------------------------------------
struct Renderer::Impl {
  static constexpr int kNoisePoolSize = 1 << 17;
  static constexpr int kLevels = RenderOptions::kTextureLog2 - 1;  // kTextureSize .. 4 texels

  std::shared_ptr<const RayMap> rays;
  // Ground node grid: pixel coordinates of the nodes and their exact undistorted rays.
  std::vector<int> node_u, node_v;
  std::vector<Eigen::Vector2d> node_ray;  // node_v.size() x node_u.size()
  // Mip pyramid of the ground texture (level L has kTextureSize >> L texels per side).
  GroundTexture tex;
  std::vector<uint8_t> tex_all;  // all mip levels back to back, then the sky and mean entries
  size_t level_offset[kLevels] = {};
  size_t sky_pos = 0;
  size_t mean_pos = 0;
  // Vignetting and exposure as a 8.8 fixed-point gain g = max(0, row_gain[v] - col_gain3[3u+c]).
  std::vector<int32_t> row_gain;
  std::vector<uint16_t> col_gain3;
  // Noise pool (int8, std noise_sigma) and the per-row offsets of the current frame.
  std::vector<int16_t> noise;
  std::vector<int> row_noise_offset;
  std::map<long, std::unique_ptr<GripperImage>> gripper_cache;  // by retraction [mm]
  // Scratch.
  std::vector<uint8_t> row_rgb;
  std::vector<float> sd;
  // Per-frame ground nodes in world (x, y) and validity.
  std::vector<Eigen::Vector2d> node_world;
  std::vector<Eigen::Vector2d> node_tex;  // node_world / ground_texel_m
  std::vector<double> inv_span_u;         // 1 / (node_u[k + 1] - node_u[k])
  // Ground walk of one block (two node cells, or one at the right border) along the current
  // row: texel coordinate x(q) = x0 + q D0 + q (q - 1) E / 2 at pixel q of the block (a
  // quadratic through the block's three node columns), each parameter linear in the row.
  // Values are texel coordinates of the block's mip level times 2^38 (10.22 fixed point with
  // 16 more bits for the per-row accumulation); r_* are the per-row increments.
  struct BlockWalk {
    int64_t x, y, dx, dy, ex, ey;
    int64_t r_x, r_y, r_dx, r_dy, r_ex, r_ey;
    uint32_t base;
    int log2n;
    int mode;    // 0 walk, 1 exact per pixel, 2 mean colour
    int k0, k1;  // first node column, last node column (k0 + 1 or k0 + 2)
  };
  std::vector<BlockWalk> walk;
  std::vector<uint8_t> node_ok;
  std::vector<uint8_t> cell_level;
  bool avx2 = false;  // AVX2 kernels (allowed by RenderOptions::max_simd and the CPU has them)
  // And AVX-512 VBMI: the ground pass fetches palette indices (row_idx) and expands a row at
  // a time (ExpandRowVbmi) instead of looking colours up per pixel.
  bool vbmi = false;
  std::vector<uint8_t> row_idx;
  std::vector<uint8_t> planes;  // palette R, G, B bytes, 256 each
  // The view cone: every pixel's ray (x, y, 1) lies in {x_min z <= x <= x_max z} (widened by a
  // margin; as inward unit normals of the side planes through the camera centre) and, row by
  // row, in y_min[v] z <= y <= y_max[v] z (a band's cone is built from its rows).
  Eigen::Vector3d cone_normal_x[2];
  std::vector<float> row_y_min, row_y_max;

  int Gain(int u, int v) const { return std::max(0, row_gain[v] - col_gain3[3 * u]); }
};

Renderer::Renderer(const CameraModel& camera, const RenderOptions& options)
    : camera_(camera), options_(options), impl_(std::make_unique<Impl>()) {
  std::string err = camera.Validate();
  if (err.empty()) err = options.Validate();
  if (!err.empty()) throw std::invalid_argument(err);
  Impl& im = *impl_;
  const int w = camera.width;
  const int h = camera.height;
  im.rays = GetRayMap(camera);
  {
    float x_min = 0.0f, x_max = 0.0f;
    im.row_y_min.assign(h, 0.0f);
    im.row_y_max.assign(h, 0.0f);
    const std::vector<float>& xy = im.rays->xy;
    for (int v = 0; v < h; ++v) {
      const float* row = xy.data() + 2ull * v * w;
      im.row_y_min[v] = im.row_y_max[v] = row[1];
      for (int u = 0; u < w; ++u) {
        x_min = std::min(x_min, row[2 * u]);
        x_max = std::max(x_max, row[2 * u]);
        im.row_y_min[v] = std::min(im.row_y_min[v], row[2 * u + 1]);
        im.row_y_max[v] = std::max(im.row_y_max[v], row[2 * u + 1]);
      }
    }
    const double mx = kConeMarginPx / camera.fx;
    im.cone_normal_x[0] = Eigen::Vector3d(-1.0, 0.0, x_max + mx).normalized();    // x <= x_max z
    im.cone_normal_x[1] = Eigen::Vector3d(1.0, 0.0, -(x_min - mx)).normalized();  // x >= x_min z
  }
  im.avx2 = options.max_simd >= RenderOptions::Simd::kAvx2 && CpuHasAvx2();
  im.vbmi = im.avx2 && options.max_simd >= RenderOptions::Simd::kAvx512 && CpuHasVbmi();

  // Node grid every kBlockPx pixels, the last node on the last pixel.
  for (int u = 0;; u += kBlockPx) {
    im.node_u.push_back(std::min(u, w - 1));
    if (u >= w - 1) break;
  }
  for (int v = 0;; v += kBlockPx) {
    im.node_v.push_back(std::min(v, h - 1));
    if (v >= h - 1) break;
  }
  for (int v : im.node_v) {
    for (int u : im.node_u) {
      const Eigen::Vector3d r = camera.Unproject(Eigen::Vector2d(u, v));
      im.node_ray.emplace_back(r.x(), r.y());
    }
  }
  im.node_world.resize(im.node_ray.size());
  im.node_tex.resize(im.node_ray.size());
  for (size_t k = 0; k + 1 < im.node_u.size(); ++k) {
    im.inv_span_u.push_back(1.0 / (im.node_u[k + 1] - im.node_u[k]));
  }
  im.node_ok.resize(im.node_ray.size());
  im.cell_level.resize(im.node_ray.size());

  // Texture pyramid.
  Eigen::Vector3d albedo;
  LookupColor(options.ground_color, &albedo);
  im.tex = MakeGroundTexture(RenderOptions::kTextureSize, Impl::kLevels, albedo,
                             options.ground_contrast, options.ground_seed);
  {
    const std::vector<uint8_t>& last = im.tex.levels.back();
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (uint8_t i : last) {
      const uint32_t c = im.tex.palette[i];
      mean += Eigen::Vector3d(c & 255u, (c >> 8) & 255u, (c >> 16) & 255u);
    }
    mean /= 255.0 * last.size();
    im.tex.palette[kMeanEntry] = PackRgb(mean.x(), mean.y(), mean.z());
    Eigen::Vector3d sky;
    LookupColor(options.sky_color, &sky);
    im.tex.palette[kSkyEntry] = PackRgb(sky.x(), sky.y(), sky.z());
    for (int l = 0; l < Impl::kLevels; ++l) {
      im.level_offset[l] = im.tex_all.size();
      const int log2n = RenderOptions::kTextureLog2 - l;
      const int n = 1 << log2n;
      std::vector<uint8_t> tiled(static_cast<size_t>(std::max(n, 8)) * std::max(n, 8), 0);
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
          tiled[TiledOffset(x, y, log2n)] = im.tex.levels[l][static_cast<size_t>(y) * n + x];
        }
      }
      im.tex_all.insert(im.tex_all.end(), tiled.begin(), tiled.end());
    }
    im.sky_pos = im.tex_all.size();
    im.tex_all.push_back(static_cast<uint8_t>(kSkyEntry));
    im.mean_pos = im.tex_all.size();
    im.tex_all.push_back(static_cast<uint8_t>(kMeanEntry));
    im.tex_all.insert(im.tex_all.end(), 3, 0);  // the AVX2 gather reads 4 bytes per texel
    im.tex.levels.clear();
  }

  // Vignetting V = 1 - s rho^2, rho = distance to the principal point / farthest corner distance;
  // separable in u and v, so g(u, v) = row_gain[v] - col_gain[u] in 8.8 fixed point.
  double corner2 = 0.0;
  for (double cu : {-0.5, w - 0.5}) {
    for (double cv : {-0.5, h - 0.5}) {
      corner2 = std::max(corner2,
                         (cu - camera.cx) * (cu - camera.cx) + (cv - camera.cy) * (cv - camera.cy));
    }
  }
  const double g256 = 256.0 * options.exposure_gain;
  const double s = options.vignetting_strength / corner2;
  im.row_gain.resize(h);
  for (int v = 0; v < h; ++v) {
    im.row_gain[v] =
        static_cast<int32_t>(std::lround(g256 * (1.0 - s * (v - camera.cy) * (v - camera.cy))));
  }
  im.col_gain3.resize(3ull * w);
  for (int u = 0; u < w; ++u) {
    const auto c = static_cast<uint16_t>(std::lround(g256 * s * (u - camera.cx) * (u - camera.cx)));
    im.col_gain3[3 * u] = im.col_gain3[3 * u + 1] = im.col_gain3[3 * u + 2] = c;
  }

  // Noise pool.
  im.noise.resize(Impl::kNoisePoolSize);
  Rng rng(0xC0FFEEull);
  for (auto& n : im.noise) {
    n = static_cast<int16_t>(
        std::clamp(std::lround(options.noise_sigma * rng.Gaussian()), -255l, 255l));
  }
  im.row_noise_offset.resize(h);
  im.row_rgb.resize(3ull * w + 32);  // block writes run up to 28 bytes past the row
  im.row_idx.resize(w + 16);         // index block writes run up to 7 bytes past the row
  im.planes.resize(768);
  for (int i = 0; i < 256; ++i) {
    for (int c = 0; c < 3; ++c) im.planes[256 * c + i] = (im.tex.palette[i] >> (8 * c)) & 255u;
  }

  if (options.gripper_visible) {
    im.gripper_cache[0] = BuildGripperImage(camera, *im.rays, options.gripper, 0.0);
  }
}

Renderer::~Renderer() = default;

namespace {

// World (x, y) where the camera ray r_C = (x, y, 1) meets z = 0; false when it misses.
inline bool IntersectGround(const Eigen::Matrix3d& R_WC, const Eigen::Vector3d& p_WC, double x,
                            double y, Eigen::Vector2d* out) {
  const Eigen::Vector3d d = R_WC * Eigen::Vector3d(x, y, 1.0);
  if (d.z() > -1e-9) return false;
  const double t = -p_WC.z() / d.z();
  if (t > 1e5) return false;  // beyond 100 km: treat as horizon
  *out = Eigen::Vector2d(p_WC.x() + t * d.x(), p_WC.y() + t * d.y());
  return true;
}

// One output row: dst[i] = sat(mulhi(src[i] << 8, max(0, a - b[i])) + noise[i]), i < n.
void ShadeRow(const uint8_t* src, const uint16_t* b, int a, const int16_t* noise, int n,
              uint8_t* dst) {
  int i = 0;
#if defined(__SSE2__)
  const __m128i zero = _mm_setzero_si128();
  const __m128i va = _mm_set1_epi16(static_cast<int16_t>(std::clamp(a, 0, 32767)));
  for (; i + 16 <= n; i += 16) {
    const __m128i s = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i));
    const __m128i n_lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(noise + i));
    const __m128i n_hi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(noise + i + 8));
    const __m128i b_lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i));
    const __m128i b_hi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i + 8));
    const __m128i p_lo = _mm_mulhi_epu16(_mm_unpacklo_epi8(zero, s), _mm_subs_epu16(va, b_lo));
    const __m128i p_hi = _mm_mulhi_epu16(_mm_unpackhi_epi8(zero, s), _mm_subs_epu16(va, b_hi));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i),
                     _mm_packus_epi16(_mm_adds_epi16(p_lo, n_lo), _mm_adds_epi16(p_hi, n_hi)));
  }
#endif
  for (; i < n; ++i) {
    const int g = std::max(0, a - b[i]);
    const int p = (src[i] * 256 * g) >> 16;
    dst[i] = static_cast<uint8_t>(std::clamp(p + noise[i], 0, 255));
  }
}

// The colours of the four texels at offsets (lo, lo >> 32, hi, hi >> 32) as 12 bytes RGB, with
// two stores (the texel walks of every width end here).
inline void StoreFourTexels(uint64_t lo, uint64_t hi, const uint8_t* tex, const uint32_t* palette,
                            uint8_t* out) {
  const uint64_t t0 = palette[tex[static_cast<uint32_t>(lo)]];
  const uint64_t t1 = palette[tex[lo >> 32]];
  const uint64_t t2 = palette[tex[static_cast<uint32_t>(hi)]];
  const uint32_t t3 = palette[tex[hi >> 32]];
  const uint64_t first = t0 | (t1 << 24) | (t2 << 48);
  const uint32_t second = static_cast<uint32_t>(t2 >> 16) | (t3 << 8);
  std::memcpy(out, &first, 8);
  std::memcpy(out + 8, &second, 4);
}

// Texels of one block of `count` pixels, at offsets base + ((y >> 22) & m) * n + ((x >> 22) & m)
// for the 10.22 fixed-point quadratic walk x(q) = x0 + q d + q (q - 1) e / 2 (modulo 2^32: only
// the bits that survive the mask matter, so coordinates wrap for free; n <= 1024 divides 2^10).
// Writes 3 bytes per pixel to out and up to 12 bytes past the block (overwritten by the next).
inline void BlockFetch(uint32_t x0, uint32_t y0, uint32_t dx, uint32_t dy, uint32_t ex, uint32_t ey,
                       int log2n, uint32_t base, int count, const uint8_t* tex,
                       const uint32_t* palette, uint8_t* out) {
  const uint32_t m = (1u << log2n) - 1u;
#if defined(__SSE2__) && defined(__x86_64__)  // _mm_cvtsi128_si64 is 64-bit only
  // Lane i starts at pixel i: x(i) = x0 + i d + i (i - 1) e / 2, and advances by 4 pixels with
  // s(i) = x(i + 4) - x(i) = 4 d + (4 i + 6) e, which itself grows by 16 e.
  __m128i vx =
      _mm_setr_epi32(static_cast<int>(x0), static_cast<int>(x0 + dx),
                     static_cast<int>(x0 + 2 * dx + ex), static_cast<int>(x0 + 3 * dx + 3 * ex));
  __m128i vy =
      _mm_setr_epi32(static_cast<int>(y0), static_cast<int>(y0 + dy),
                     static_cast<int>(y0 + 2 * dy + ey), static_cast<int>(y0 + 3 * dy + 3 * ey));
  __m128i sx =
      _mm_setr_epi32(static_cast<int>(4 * dx + 6 * ex), static_cast<int>(4 * dx + 10 * ex),
                     static_cast<int>(4 * dx + 14 * ex), static_cast<int>(4 * dx + 18 * ex));
  __m128i sy =
      _mm_setr_epi32(static_cast<int>(4 * dy + 6 * ey), static_cast<int>(4 * dy + 10 * ey),
                     static_cast<int>(4 * dy + 14 * ey), static_cast<int>(4 * dy + 18 * ey));
  const __m128i gx = _mm_set1_epi32(static_cast<int>(16 * ex));
  const __m128i gy = _mm_set1_epi32(static_cast<int>(16 * ey));
  // TiledOffset straight from the fixed-point coordinates (see there).
  const __m128i mx_lo = _mm_set1_epi32(static_cast<int>(m & 7u));
  const __m128i mx_hi = _mm_set1_epi32(static_cast<int>((m & ~7u) << 3));
  const __m128i my_lo = _mm_set1_epi32(static_cast<int>((m & 7u) << 3));
  const __m128i my_hi = _mm_set1_epi32(static_cast<int>((m & ~7u) << log2n));
  const __m128i vb = _mm_set1_epi32(static_cast<int>(base));
  const __m128i shift_y = _mm_cvtsi32_si128(22 - log2n);
  for (int q = 0; q < count; q += 4) {
    const __m128i ix = _mm_or_si128(_mm_and_si128(_mm_srli_epi32(vx, 22), mx_lo),
                                    _mm_and_si128(_mm_srli_epi32(vx, 19), mx_hi));
    const __m128i iy = _mm_or_si128(_mm_and_si128(_mm_srli_epi32(vy, 19), my_lo),
                                    _mm_and_si128(_mm_srl_epi32(vy, shift_y), my_hi));
    // Fetch right here (the loads are the bottleneck: no round trip through memory for the
    // offsets): four palette texels packed into 12 bytes with two stores.
    const __m128i off = _mm_add_epi32(vb, _mm_or_si128(ix, iy));
    StoreFourTexels(static_cast<uint64_t>(_mm_cvtsi128_si64(off)),
                    static_cast<uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(off, off))), tex,
                    palette, out + 3 * q);
    vx = _mm_add_epi32(vx, sx);
    vy = _mm_add_epi32(vy, sy);
    sx = _mm_add_epi32(sx, gx);
    sy = _mm_add_epi32(sy, gy);
  }
#else
  for (int q = 0; q < count; ++q) {
    const uint32_t texel = palette[tex[base + TiledOffset((x0 >> 22) & m, (y0 >> 22) & m, log2n)]];
    std::memcpy(out + 3 * q, &texel, 4);
    x0 += dx;
    y0 += dy;
    dx += ex;
    dy += ey;
  }
#endif
}

#if defined(MAGPIE_RENDER_AVX2)
// ShadeRow with 32 bytes per step: the same integer operations in the same order, so the same
// bytes as the SSE2 / scalar path.
__attribute__((target("avx2"))) void ShadeRowAvx2(const uint8_t* src, const uint16_t* b, int a,
                                                  const int16_t* noise, int n, uint8_t* dst) {
  int i = 0;
  const __m256i va = _mm256_set1_epi16(static_cast<int16_t>(std::clamp(a, 0, 32767)));
  for (; i + 32 <= n; i += 32) {
    const __m256i s_lo = _mm256_slli_epi16(
        _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i))), 8);
    const __m256i s_hi = _mm256_slli_epi16(
        _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i + 16))), 8);
    const __m256i b_lo = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b + i));
    const __m256i b_hi = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(b + i + 16));
    const __m256i n_lo = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(noise + i));
    const __m256i n_hi = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(noise + i + 16));
    const __m256i p_lo =
        _mm256_adds_epi16(_mm256_mulhi_epu16(s_lo, _mm256_subs_epu16(va, b_lo)), n_lo);
    const __m256i p_hi =
        _mm256_adds_epi16(_mm256_mulhi_epu16(s_hi, _mm256_subs_epu16(va, b_hi)), n_hi);
    // packus works per 128-bit lane: [lo 0-7, hi 0-7 | lo 8-15, hi 8-15] -> in order.
    const __m256i packed = _mm256_permute4x64_epi64(_mm256_packus_epi16(p_lo, p_hi), 0xD8);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + i), packed);
  }
  if (i < n) ShadeRow(src + i, b + i, a, noise + i, n - i, dst + i);
}

// BlockFetch with eight lanes: the same texel offsets modulo 2^32, so the same texels. kIndices:
// writes the palette indices (1 byte per pixel, up to 7 bytes past the block) for ExpandRowVbmi;
// otherwise the colours (3 bytes per pixel, up to 28 bytes past the block). Either way the next
// block overwrites the excess and the row buffers have slack.
template <bool kIndices>
__attribute__((target("avx2"))) void BlockFetchAvx2T(uint32_t x0, uint32_t y0, uint32_t dx,
                                                     uint32_t dy, uint32_t ex, uint32_t ey,
                                                     int log2n, uint32_t base, int count,
                                                     const uint8_t* tex, const uint32_t* palette,
                                                     uint8_t* out) {
  const uint32_t m = (1u << log2n) - 1u;
  // Lane i starts at pixel i: x(i) = x0 + i d + i (i - 1) e / 2, and advances by 8 pixels with
  // s(i) = x(i + 8) - x(i) = 8 d + (8 i + 28) e, which itself grows by 64 e.
  const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  const __m256i tri = _mm256_setr_epi32(0, 0, 1, 3, 6, 10, 15, 21);          // i (i - 1) / 2
  const __m256i s_lane = _mm256_setr_epi32(28, 36, 44, 52, 60, 68, 76, 84);  // 8 i + 28
  // (No lambdas here: they would not inherit the target attribute.)
  const __m256i vdx = _mm256_set1_epi32(static_cast<int>(dx));
  const __m256i vdy = _mm256_set1_epi32(static_cast<int>(dy));
  const __m256i vex = _mm256_set1_epi32(static_cast<int>(ex));
  const __m256i vey = _mm256_set1_epi32(static_cast<int>(ey));
  __m256i vx = _mm256_add_epi32(
      _mm256_set1_epi32(static_cast<int>(x0)),
      _mm256_add_epi32(_mm256_mullo_epi32(lane, vdx), _mm256_mullo_epi32(tri, vex)));
  __m256i vy = _mm256_add_epi32(
      _mm256_set1_epi32(static_cast<int>(y0)),
      _mm256_add_epi32(_mm256_mullo_epi32(lane, vdy), _mm256_mullo_epi32(tri, vey)));
  __m256i sx = _mm256_add_epi32(_mm256_slli_epi32(vdx, 3), _mm256_mullo_epi32(s_lane, vex));
  __m256i sy = _mm256_add_epi32(_mm256_slli_epi32(vdy, 3), _mm256_mullo_epi32(s_lane, vey));
  const __m256i gx = _mm256_set1_epi32(static_cast<int>(64 * ex));
  const __m256i gy = _mm256_set1_epi32(static_cast<int>(64 * ey));
  // TiledOffset straight from the fixed-point coordinates (see there).
  const __m256i mx_lo = _mm256_set1_epi32(static_cast<int>(m & 7u));
  const __m256i mx_hi = _mm256_set1_epi32(static_cast<int>((m & ~7u) << 3));
  const __m256i my_lo = _mm256_set1_epi32(static_cast<int>((m & 7u) << 3));
  const __m256i my_hi = _mm256_set1_epi32(static_cast<int>((m & ~7u) << log2n));
  const __m256i vb = _mm256_set1_epi32(static_cast<int>(base));
  const __m128i shift_y = _mm_cvtsi32_si128(22 - log2n);
  for (int q = 0; q < count; q += 8) {
    const __m256i ix = _mm256_or_si256(_mm256_and_si256(_mm256_srli_epi32(vx, 22), mx_lo),
                                       _mm256_and_si256(_mm256_srli_epi32(vx, 19), mx_hi));
    const __m256i iy = _mm256_or_si256(_mm256_and_si256(_mm256_srli_epi32(vy, 19), my_lo),
                                       _mm256_and_si256(_mm256_srl_epi32(vy, shift_y), my_hi));
    const __m256i off = _mm256_add_epi32(vb, _mm256_or_si256(ix, iy));
    const __m128i halves[2] = {_mm256_castsi256_si128(off), _mm256_extracti128_si256(off, 1)};
    if constexpr (kIndices) {
      uint64_t packed = 0;
      for (int hf = 0; hf < 2; ++hf) {
        const auto lo = static_cast<uint64_t>(_mm_cvtsi128_si64(halves[hf]));
        const auto hi = static_cast<uint64_t>(_mm_extract_epi64(halves[hf], 1));
        const uint64_t four = static_cast<uint64_t>(tex[static_cast<uint32_t>(lo)]) |
                              static_cast<uint64_t>(tex[lo >> 32]) << 8 |
                              static_cast<uint64_t>(tex[static_cast<uint32_t>(hi)]) << 16 |
                              static_cast<uint64_t>(tex[hi >> 32]) << 24;
        packed |= four << (32 * hf);
      }
      std::memcpy(out + q, &packed, 8);
    } else {
      for (int hf = 0; hf < 2; ++hf) {
        StoreFourTexels(static_cast<uint64_t>(_mm_cvtsi128_si64(halves[hf])),
                        static_cast<uint64_t>(_mm_extract_epi64(halves[hf], 1)), tex, palette,
                        out + 3 * q + 12 * hf);
      }
    }
    vx = _mm256_add_epi32(vx, sx);
    vy = _mm256_add_epi32(vy, sy);
    sx = _mm256_add_epi32(sx, gx);
    sy = _mm256_add_epi32(sy, gy);
  }
}

// ShadeRow with 64 bytes per step (AVX-512BW), the same integer operations.
__attribute__((target("avx512f,avx512bw"))) void ShadeRowAvx512(const uint8_t* src,
                                                                const uint16_t* b, int a,
                                                                const int16_t* noise, int n,
                                                                uint8_t* dst) {
  int i = 0;
  const __m512i va = _mm512_set1_epi16(static_cast<int16_t>(std::clamp(a, 0, 32767)));
  const __m512i order = _mm512_setr_epi64(0, 2, 4, 6, 1, 3, 5, 7);
  for (; i + 64 <= n; i += 64) {
    const __m512i s_lo = _mm512_slli_epi16(
        _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(src + i))), 8);
    const __m512i s_hi = _mm512_slli_epi16(
        _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(src + i + 32))),
        8);
    const __m512i p_lo = _mm512_adds_epi16(
        _mm512_mulhi_epu16(s_lo, _mm512_subs_epu16(va, _mm512_loadu_si512(b + i))),
        _mm512_loadu_si512(noise + i));
    const __m512i p_hi = _mm512_adds_epi16(
        _mm512_mulhi_epu16(s_hi, _mm512_subs_epu16(va, _mm512_loadu_si512(b + i + 32))),
        _mm512_loadu_si512(noise + i + 32));
    // packus works per 128-bit lane: 64-bit halves [lo 0-7, hi 0-7, lo 8-15, hi 8-15, ...].
    _mm512_storeu_si512(
        dst + i, _mm512_maskz_permutexvar_epi64(0xFF, order, _mm512_packus_epi16(p_lo, p_hi)));
  }
  if (i < n) ShadeRowAvx2(src + i, b + i, a, noise + i, n - i, dst + i);
}

constexpr auto& BlockFetchAvx2 = BlockFetchAvx2T<false>;
constexpr auto& BlockFetchIndicesAvx2 = BlockFetchAvx2T<true>;

// Palette indices -> RGB (3 bytes per pixel) for n pixels, 64 at a time with AVX-512 VBMI byte
// permutes: per channel two 128-entry table lookups (vpermi2b) and a blend on the index's top
// bit, then the three planes interleaved by byte permutes. The same bytes as palette lookups.
// `planes`: the palette's R, G, B bytes, 256 each. Writes up to 3 bytes past the row (slack).
__attribute__((target("avx512f,avx512bw,avx512vbmi"))) void ExpandRowVbmi(const uint8_t* idx, int n,
                                                                          const uint8_t* planes,
                                                                          const uint32_t* palette,
                                                                          uint8_t* rgb) {
  __m512i table[3][4];
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 4; ++k) table[c][k] = _mm512_loadu_si512(planes + 256 * c + 64 * k);
  }
  // Output vector j (bytes 64 j .. 64 j + 63 of 192) takes byte b from pixel p = (64 j + b) / 3,
  // channel (64 j + b) % 3: R and G through one two-table permute (G at +64), B masked in.
  struct Interleave {
    uint8_t rg_index[3][64];
    uint8_t b_index[3][64];
    uint64_t b_mask[3] = {0, 0, 0};
  };
  static const Interleave kInterleave = [] {
    Interleave t{};
    for (int j = 0; j < 3; ++j) {
      for (int b = 0; b < 64; ++b) {
        const int k = 64 * j + b;
        const int p = k / 3;
        const int c = k % 3;
        t.rg_index[j][b] = static_cast<uint8_t>(c == 1 ? 64 + p : p);
        t.b_index[j][b] = static_cast<uint8_t>(p);
        if (c == 2) t.b_mask[j] |= 1ull << b;
      }
    }
    return t;
  }();
  __m512i rg_perm[3];
  __m512i b_perm[3];
  __mmask64 b_mask[3];
  for (int j = 0; j < 3; ++j) {
    rg_perm[j] = _mm512_loadu_si512(kInterleave.rg_index[j]);
    b_perm[j] = _mm512_loadu_si512(kInterleave.b_index[j]);
    b_mask[j] = kInterleave.b_mask[j];
  }
  int i = 0;
  for (; i + 64 <= n; i += 64) {
    const __m512i x = _mm512_loadu_si512(idx + i);
    const __mmask64 high = _mm512_movepi8_mask(x);  // index >= 128
    __m512i ch[3];
    for (int c = 0; c < 3; ++c) {
      const __m512i lo = _mm512_permutex2var_epi8(table[c][0], x, table[c][1]);
      const __m512i hi = _mm512_permutex2var_epi8(table[c][2], x, table[c][3]);
      ch[c] = _mm512_mask_blend_epi8(high, lo, hi);
    }
    for (int j = 0; j < 3; ++j) {
      const __m512i rg = _mm512_permutex2var_epi8(ch[0], rg_perm[j], ch[1]);
      const __m512i out = _mm512_mask_permutexvar_epi8(rg, b_mask[j], b_perm[j], ch[2]);
      _mm512_storeu_si512(rgb + 3 * i + 64 * j, out);
    }
  }
  for (; i < n; ++i) std::memcpy(rgb + 3 * i, &palette[idx[i]], 4);
}

// The signed distance pass of an object (Render, "Discs and distractors") for `count` pixels
// of one row, four at a time: the operations of the scalar code in the same order (Eigen's
// 3-vector dot product is (x0 y0 + x1 y1) + x2 y2; division and square root are correctly
// rounded in both, and no FMA is enabled), so the same floats.
__attribute__((target("avx2"))) void SignedDistanceAvx2(const float* rays, int count,
                                                        const SdObject& o, float miss, float* out) {
  const __m256d n0 = _mm256_set1_pd(o.n[0]), n1 = _mm256_set1_pd(o.n[1]),
                n2 = _mm256_set1_pd(o.n[2]), nc = _mm256_set1_pd(o.nc);
  const __m256d c0 = _mm256_set1_pd(o.c[0]), c1 = _mm256_set1_pd(o.c[1]),
                c2 = _mm256_set1_pd(o.c[2]);
  const __m256d e10 = _mm256_set1_pd(o.e1[0]), e11 = _mm256_set1_pd(o.e1[1]),
                e12 = _mm256_set1_pd(o.e1[2]);
  const __m256d e20 = _mm256_set1_pd(o.e2[0]), e21 = _mm256_set1_pd(o.e2[1]),
                e22 = _mm256_set1_pd(o.e2[2]);
  const __m256d radius = _mm256_set1_pd(o.radius), half_l = _mm256_set1_pd(o.half_l),
                half_w = _mm256_set1_pd(o.half_w), cos60 = _mm256_set1_pd(o.cos60),
                sin60 = _mm256_set1_pd(o.sin60);
  const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd(), tiny = _mm256_set1_pd(1e-12);
  const __m256d abs_mask = _mm256_castsi256_pd(_mm256_set1_epi64x(0x7FFFFFFFFFFFFFFFll));
  const __m128 vmiss = _mm_set1_ps(miss);
  int i = 0;
  for (; i + 4 <= count; i += 4) {
    // (x, y) of four pixels, deinterleaved, to double.
    const __m128 xy01 = _mm_loadu_ps(rays + 2 * i);
    const __m128 xy23 = _mm_loadu_ps(rays + 2 * i + 4);
    const __m256d x = _mm256_cvtps_pd(_mm_shuffle_ps(xy01, xy23, _MM_SHUFFLE(2, 0, 2, 0)));
    const __m256d y = _mm256_cvtps_pd(_mm_shuffle_ps(xy01, xy23, _MM_SHUFFLE(3, 1, 3, 1)));
    const __m256d denom = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(n0, x), _mm256_mul_pd(n1, y)),
                                        _mm256_mul_pd(n2, one));
    const __m256d t = _mm256_div_pd(nc, denom);
    const __m256d q0 = _mm256_sub_pd(_mm256_mul_pd(t, x), c0);
    const __m256d q1 = _mm256_sub_pd(_mm256_mul_pd(t, y), c1);
    const __m256d q2 = _mm256_sub_pd(_mm256_mul_pd(t, one), c2);
    const __m256d a = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(e10, q0), _mm256_mul_pd(e11, q1)),
                                    _mm256_mul_pd(e12, q2));
    const __m256d b = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(e20, q0), _mm256_mul_pd(e21, q1)),
                                    _mm256_mul_pd(e22, q2));
    __m256d dist;
    if (o.kind < 0) {
      dist = _mm256_sub_pd(radius,
                           _mm256_sqrt_pd(_mm256_add_pd(_mm256_mul_pd(a, a), _mm256_mul_pd(b, b))));
    } else if (o.kind == Distractor::kTriangle) {
      // std::min({p, q, r}): q if q < p, then r if r < that (min_pd(u, v) = u < v ? u : v).
      const __m256d p0 = _mm256_add_pd(radius, a);
      const __m256d p1 =
          _mm256_sub_pd(radius, _mm256_add_pd(_mm256_mul_pd(cos60, a), _mm256_mul_pd(sin60, b)));
      const __m256d p2 =
          _mm256_sub_pd(radius, _mm256_sub_pd(_mm256_mul_pd(cos60, a), _mm256_mul_pd(sin60, b)));
      dist = _mm256_min_pd(p2, _mm256_min_pd(p1, p0));
    } else {
      // std::min(p, q) = q < p ? q : p.
      const __m256d p0 = _mm256_sub_pd(half_l, _mm256_and_pd(a, abs_mask));
      const __m256d p1 = _mm256_sub_pd(half_w, _mm256_and_pd(b, abs_mask));
      dist = _mm256_min_pd(p1, p0);
    }
    const __m256d ok =
        _mm256_and_pd(_mm256_cmp_pd(_mm256_and_pd(denom, abs_mask), tiny, _CMP_GT_OQ),
                      _mm256_cmp_pd(t, zero, _CMP_GT_OQ));
    const __m128 sd = _mm256_cvtpd_ps(dist);
    // The 64-bit lane masks to 32-bit ones (the low half of each lane).
    const __m128 okf = _mm256_castps256_ps128(
        _mm256_permutevar8x32_ps(_mm256_castpd_ps(ok), _mm256_setr_epi32(0, 2, 4, 6, 0, 2, 4, 6)));
    _mm_storeu_ps(out + i, _mm_blendv_ps(vmiss, sd, okf));
  }
}

#else
void SignedDistanceAvx2(const float*, int, const SdObject&, float, float*) {}
constexpr auto& BlockFetchAvx2 = BlockFetch;  // never selected: Impl::avx2 stays false
constexpr auto& BlockFetchIndicesAvx2 = BlockFetch;
constexpr auto& ShadeRowAvx2 = ShadeRow;
constexpr auto& ShadeRowAvx512 = ShadeRow;
void ExpandRowVbmi(const uint8_t*, int, const uint8_t*, const uint32_t*, uint8_t*) {}
#endif

// Mip level of a node cell: the texel closest to the pixel footprint (metres per pixel along the
// cell's edges from its top-left node n00 to n01 (right) and n10 (below)).
// Level L = round(log2(footprint / texel0)), clamped, by comparing squares against 2^(2L - 1)
// (no libm call: this runs for every cell of every frame).
inline int CellLevel(const Eigen::Vector2d& n00, const Eigen::Vector2d& n01,
                     const Eigen::Vector2d& n10, double span_u, double span_v, double texel0) {
  const double fp2 = std::max((n01 - n00).squaredNorm() / (span_u * span_u),
                              (n10 - n00).squaredNorm() / (span_v * span_v));
  const double r2 = fp2 / (texel0 * texel0);
  int level = 0;
  double threshold = 2.0;  // (2^(L + 1/2))^2 for L = 0
  while (level < RenderOptions::kTextureLog2 - 2 && r2 >= threshold) {
    ++level;
    threshold *= 4.0;
  }
  return level;
}

// Quadratic through (0, p0), (s1, p1), (s1 + s2, p2) as p(q) = p0 + q d + q (q - 1) e / 2.
inline void QuadraticWalk(double p0, double p1, double p2, double s1, double s2, double* d,
                          double* e) {
  const double a = (p1 - p0) / s1;
  const double c = ((p2 - p1) / s2 - a) / (s1 + s2);  // p = p0 + a q + c q (q - s1)
  *e = 2.0 * c;
  *d = a + c * (1.0 - s1);
}

}  // namespace

bool Renderer::GroundPointAtPixel(const Eigen::Isometry3d& T_WC, double u, double v,
                                  bool interpolated, Eigen::Vector2d* p_W) const {
  const Eigen::Matrix3d R_WC = T_WC.linear();
  const Eigen::Vector3d p_WC = T_WC.translation();
  if (!interpolated) {
    const Eigen::Vector3d r = camera_.Unproject(Eigen::Vector2d(u, v));
    return IntersectGround(R_WC, p_WC, r.x(), r.y(), p_W);
  }
  // The ground pass's model: node rows j, j + 1 interpolated linearly in v; along u, blocks of
  // two cells of equal mip level (paired greedily from the left) follow the quadratic through
  // their three node columns, a lone cell the line through its two.
  const Impl& im = *impl_;
  const int nu = static_cast<int>(im.node_u.size());
  const int nv = static_cast<int>(im.node_v.size());
  const int j = std::clamp(static_cast<int>(v) / kBlockPx, 0, nv - 2);
  std::vector<Eigen::Vector2d> top(nu);
  std::vector<Eigen::Vector2d> bot(nu);
  for (int k = 0; k < nu; ++k) {
    const Eigen::Vector2d& rt = im.node_ray[j * nu + k];
    const Eigen::Vector2d& rb = im.node_ray[(j + 1) * nu + k];
    if (!IntersectGround(R_WC, p_WC, rt.x(), rt.y(), &top[k]) ||
        !IntersectGround(R_WC, p_WC, rb.x(), rb.y(), &bot[k])) {
      return false;
    }
  }
  const double texel0 = options_.ground_texel_m;
  const double span_v = im.node_v[j + 1] - im.node_v[j];
  auto level = [&](int k) {
    return CellLevel(top[k], top[k + 1], bot[k], im.node_u[k + 1] - im.node_u[k], span_v, texel0);
  };
  int k0 = 0;
  int k1 = 1;
  for (int k = 0; k + 1 < nu;) {
    const bool pair = k + 2 < nu && level(k + 1) == level(k);
    k0 = k;
    k1 = pair ? k + 2 : k + 1;
    if (u < im.node_u[k1] || k1 + 1 == nu) break;
    k = k1;
  }
  const double fv = (v - im.node_v[j]) / span_v;
  Eigen::Vector2d p[3];
  for (int i = 0; i <= k1 - k0; ++i) p[i] = top[k0 + i] + fv * (bot[k0 + i] - top[k0 + i]);
  const double q = u - im.node_u[k0];
  const double s1 = im.node_u[k0 + 1] - im.node_u[k0];
  if (k1 == k0 + 1) {
    *p_W = p[0] + q / s1 * (p[1] - p[0]);
  } else {
    const double s2 = im.node_u[k1] - im.node_u[k0 + 1];
    for (int axis = 0; axis < 2; ++axis) {
      double d;
      double e;
      QuadraticWalk(p[0][axis], p[1][axis], p[2][axis], s1, s2, &d, &e);
      (*p_W)[axis] = p[0][axis] + q * d + 0.5 * q * (q - 1.0) * e;
    }
  }
  return true;
}

bool Renderer::Render(const Eigen::Isometry3d& T_WC, const Scene& scene, uint64_t frame_seed,
                      cv::Mat* rgb, double gripper_retraction_m) {
  return RenderRows(T_WC, scene, frame_seed, rgb, gripper_retraction_m, 0, camera_.height);
}

bool Renderer::RenderRows(const Eigen::Isometry3d& T_WC, const Scene& scene, uint64_t frame_seed,
                          cv::Mat* rgb, double gripper_retraction_m, int v_begin, int v_end) {
  const int w = camera_.width;
  const int h = camera_.height;
  if (rgb == nullptr || v_begin < 0 || v_end > h || v_begin >= v_end) {
    ++counters_.frames_rejected;
    return false;
  }
  // A frame rendered in bands counts (and counts its rejected objects) once: in the band that
  // holds row 0.
  const bool first_band = v_begin == 0;
  Impl& im = *impl_;
  rgb->create(h, w, CV_8UC3);
  const Eigen::Matrix3d R_WC = T_WC.linear();
  const Eigen::Vector3d p_WC = T_WC.translation();
  if (!R_WC.allFinite() || !p_WC.allFinite() || p_WC.z() <= 1e-6 ||
      std::abs(R_WC.determinant() - 1.0) > 1e-6) {
    rgb->rowRange(v_begin, v_end).setTo(cv::Scalar::all(0));
    if (first_band) ++counters_.frames_rejected;
    return false;
  }

  // The gripper's image at this retraction (1 mm steps, built once, cached).
  static const GripperImage kNoGripper;
  const GripperImage* gripper = &kNoGripper;
  if (options_.gripper_visible) {
    if (!(gripper_retraction_m >= 0.0 && gripper_retraction_m <= 0.5)) {
      if (first_band) ++counters_.objects_rejected;
      gripper_retraction_m =
          std::isfinite(gripper_retraction_m) ? std::clamp(gripper_retraction_m, 0.0, 0.5) : 0.0;
    }
    const long key = std::lround(gripper_retraction_m * 1000.0);
    auto it = im.gripper_cache.find(key);
    if (it == im.gripper_cache.end()) {
      if (im.gripper_cache.size() >= 128) im.gripper_cache.clear();
      it = im.gripper_cache
               .emplace(key, BuildGripperImage(camera_, *im.rays, options_.gripper, key * 1e-3))
               .first;
    }
    gripper = it->second.get();
  }

  // Per-row noise offsets from the frame seed.
  const int row_len = 3 * w;
  const uint64_t seed_hash = SplitMix64(frame_seed ^ 0x6E6F697365ull);
  for (int v = v_begin; v < v_end; ++v) {
    im.row_noise_offset[v] =
        static_cast<int>(SplitMix64(seed_hash + static_cast<uint64_t>(v)) %
                         static_cast<uint64_t>(Impl::kNoisePoolSize - row_len));
  }

  // ---- Ground: exact ground points at the node grid, then per cell a mip level. ----
  // Only the cell rows j_begin..j_end - 1 that hold rows of the band (cell row j: pixel rows
  // node_v[j] .. node_v[j + 1] - 1, the last one also node_v[j + 1]).
  const int nu = static_cast<int>(im.node_u.size());
  const int nv = static_cast<int>(im.node_v.size());
  const int j_begin = std::min(v_begin / kBlockPx, nv - 2);
  const int j_end = std::min((v_end - 1) / kBlockPx, nv - 2) + 1;
  for (size_t i = static_cast<size_t>(j_begin) * nu; i < static_cast<size_t>(j_end + 1) * nu; ++i) {
    im.node_ok[i] =
        IntersectGround(R_WC, p_WC, im.node_ray[i].x(), im.node_ray[i].y(), &im.node_world[i]);
  }
  const double texel0 = options_.ground_texel_m;
  // Ground nodes in level-0 texel units for the walk below.
  for (size_t i = static_cast<size_t>(j_begin) * nu; i < static_cast<size_t>(j_end + 1) * nu; ++i) {
    im.node_tex[i] = im.node_world[i] / texel0;
  }
  double level_scale[Impl::kLevels];
  for (int l = 0; l < Impl::kLevels; ++l) level_scale[l] = 1.0 / (1 << l);
  for (int j = j_begin; j < j_end; ++j) {
    for (int k = 0; k + 1 < nu; ++k) {
      const int i = j * nu + k;
      if (!(im.node_ok[i] && im.node_ok[i + 1] && im.node_ok[i + nu] && im.node_ok[i + nu + 1])) {
        im.cell_level[i] = 255;  // some ray misses: exact per-pixel path
        continue;
      }
      im.cell_level[i] = static_cast<uint8_t>(
          CellLevel(im.node_world[i], im.node_world[i + 1], im.node_world[i + nu],
                    im.node_u[k + 1] - im.node_u[k], im.node_v[j + 1] - im.node_v[j], texel0));
    }
  }

  const float* rays = im.rays->xy.data();
  uint8_t* row_rgb = im.row_rgb.data();
  const uint8_t* tex_all = im.tex_all.data();
  const uint32_t* palette = im.tex.palette.data();
  std::vector<Impl::BlockWalk>& walk = im.walk;
  auto* const fetch = im.vbmi ? BlockFetchIndicesAvx2 : im.avx2 ? BlockFetchAvx2 : BlockFetch;
  auto* const shade = im.vbmi ? ShadeRowAvx512 : im.avx2 ? ShadeRowAvx2 : ShadeRow;
  uint8_t* const row_idx = im.row_idx.data();
  for (int j = j_begin; j < j_end; ++j) {
    const int cell_v_begin = im.node_v[j];
    const int cell_v_end = (j + 2 == nv) ? im.node_v[j + 1] + 1 : im.node_v[j + 1];
    const int row_begin = std::max(cell_v_begin, v_begin);
    const int row_end = std::min(cell_v_end, v_end);
    const double inv_span_v = 1.0 / (im.node_v[j + 1] - im.node_v[j]);
    const Eigen::Vector2d* top = im.node_tex.data() + j * nu;
    const Eigen::Vector2d* bot = top + nu;
    // Blocks of this cell row: pairs of cells with the same mip level walk a quadratic through
    // their three node columns; a lone cell walks a line.
    walk.clear();
    for (int k = 0; k + 1 < nu;) {
      Impl::BlockWalk c{};
      const int level = im.cell_level[j * nu + k];
      const bool pair = k + 2 < nu && im.cell_level[j * nu + k + 1] == level;
      c.k0 = k;
      c.k1 = pair ? k + 2 : k + 1;
      k = c.k1;
      c.mode = level == 255 ? 1 : 0;
      if (c.mode != 0) {
        walk.push_back(c);
        continue;
      }
      const double scale = level_scale[level];
      const int n_l = RenderOptions::kTextureSize >> level;
      const double s1 = im.node_u[c.k0 + 1] - im.node_u[c.k0];
      const double s2 = pair ? im.node_u[c.k1] - im.node_u[c.k0 + 1] : 1.0;
      double p[2][6];  // [top, bottom] x (x0, y0, dx, dy, ex, ey), texel units of the level
      bool ok = true;
      for (int r = 0; r < 2; ++r) {
        const Eigen::Vector2d* row = r == 0 ? top : bot;
        for (int axis = 0; axis < 2; ++axis) {
          const double p0 = row[c.k0][axis] * scale;
          const double p1 = row[c.k0 + 1][axis] * scale;
          const double p2 = pair ? row[c.k1][axis] * scale : 2.0 * p1 - p0;
          p[r][axis] = p0;
          QuadraticWalk(p0, p1, p2, s1, pair ? s2 : s1, &p[r][2 + axis], &p[r][4 + axis]);
          if (!pair) p[r][4 + axis] = 0.0;
          // 10.22 steps must stay well inside int32: at most ~256 texels per pixel.
          ok = ok && std::abs(p[r][2 + axis]) < 256.0 && std::abs(p[r][4 + axis]) < 16.0 &&
               std::abs(p0) < 1e12;
        }
      }
      if (!ok) {
        c.mode = 2;
        walk.push_back(c);
        continue;
      }
      // Wrap the start coordinates into the tile (the same shift for top and bottom keeps the
      // per-row increments exact), then to 2^38 fixed point.
      for (int axis = 0; axis < 2; ++axis) {
        const double shift = std::floor(p[0][axis] / n_l) * n_l;
        p[0][axis] -= shift;
        p[1][axis] -= shift;
      }
      constexpr double kFix = 274877906944.0;  // 2^38
      int64_t* dst[6] = {&c.x, &c.y, &c.dx, &c.dy, &c.ex, &c.ey};
      int64_t* inc[6] = {&c.r_x, &c.r_y, &c.r_dx, &c.r_dy, &c.r_ex, &c.r_ey};
      for (int i = 0; i < 6; ++i) {
        *dst[i] = static_cast<int64_t>(p[0][i] * kFix);
        *inc[i] = static_cast<int64_t>((p[1][i] - p[0][i]) * inv_span_v * kFix);
      }
      c.log2n = RenderOptions::kTextureLog2 - level;
      c.base = static_cast<uint32_t>(im.level_offset[level]);
      // A band starting inside the cell row: skip its first rows (exact integer steps, so the
      // same coordinates as walking them).
      const int64_t skip = row_begin - cell_v_begin;
      c.x += skip * c.r_x;
      c.y += skip * c.r_y;
      c.dx += skip * c.r_dx;
      c.dy += skip * c.r_dy;
      c.ex += skip * c.r_ex;
      c.ey += skip * c.r_ey;
      walk.push_back(c);
    }
    for (int v = row_begin; v < row_end; ++v) {
      for (Impl::BlockWalk& c : walk) {
        const int u_begin = im.node_u[c.k0];
        const int u_end = (c.k1 + 1 == nu) ? im.node_u[c.k1] + 1 : im.node_u[c.k1];
        if (c.mode == 0) {
          fetch(static_cast<uint32_t>(c.x >> 16), static_cast<uint32_t>(c.y >> 16),
                static_cast<uint32_t>(c.dx >> 16), static_cast<uint32_t>(c.dy >> 16),
                static_cast<uint32_t>(c.ex >> 16), static_cast<uint32_t>(c.ey >> 16), c.log2n,
                c.base, u_end - u_begin, tex_all, palette,
                im.vbmi ? row_idx + u_begin : row_rgb + 3 * u_begin);
          c.x += c.r_x;
          c.y += c.r_y;
          c.dx += c.r_dx;
          c.dy += c.r_dy;
          c.ex += c.r_ex;
          c.ey += c.r_ey;
        } else if (c.mode == 2) {
          if (im.vbmi) {
            std::fill(row_idx + u_begin, row_idx + u_end, static_cast<uint8_t>(kMeanEntry));
          } else {
            const uint32_t texel = palette[kMeanEntry];
            for (int u = u_begin; u < u_end; ++u) std::memcpy(row_rgb + 3 * u, &texel, 4);
          }
        } else {
          // Exact per pixel: some ray of this cell misses the ground (horizon in view).
          const int n_l = RenderOptions::kTextureSize >> (Impl::kLevels - 1);
          const double inv_s = 1.0 / (texel0 * (1 << (Impl::kLevels - 1)));
          for (int u = u_begin; u < u_end; ++u) {
            const size_t px = 2ull * (static_cast<size_t>(v) * w + u);
            Eigen::Vector2d g;
            uint32_t off = static_cast<uint32_t>(im.sky_pos);
            if (IntersectGround(R_WC, p_WC, rays[px], rays[px + 1], &g)) {
              const auto tx = static_cast<int64_t>(std::floor(g.x() * inv_s));
              const auto ty = static_cast<int64_t>(std::floor(g.y() * inv_s));
              off = static_cast<uint32_t>(
                  im.level_offset[Impl::kLevels - 1] +
                  TiledOffset(static_cast<uint32_t>(tx & (n_l - 1)),
                              static_cast<uint32_t>(ty & (n_l - 1)),
                              RenderOptions::kTextureLog2 - (Impl::kLevels - 1)));
            }
            if (im.vbmi) {
              row_idx[u] = tex_all[off];
            } else {
              std::memcpy(row_rgb + 3 * u, &palette[tex_all[off]], 4);
            }
          }
        }
      }
      if (im.vbmi) ExpandRowVbmi(row_idx, w, im.planes.data(), palette, row_rgb);
      // The gripper's fully covered pixels replace the ground before shading.
      if (!gripper->row_begin.empty()) {
        for (int sp = gripper->row_begin[v]; sp < gripper->row_begin[v + 1]; ++sp) {
          const GripperSpan& span = gripper->spans[sp];
          std::memcpy(row_rgb + 3 * span.u0, gripper->rgb.data() + span.rgb_offset,
                      3ull * (span.u1 - span.u0));
        }
      }
      shade(row_rgb, im.col_gain3.data(), im.row_gain[v], im.noise.data() + im.row_noise_offset[v],
            row_len, rgb->ptr<uint8_t>(v));
    }
  }

  // ---- Discs and distractors, far to near, with analytic anti-aliased coverage. ----
  const Eigen::Matrix3d R_CW = R_WC.transpose();
  const Eigen::Vector3d p_CW = -R_CW * p_WC;
  struct Item {
    double depth;
    int index;  // >= 0 disc, < 0 distractor -(index + 1)
  };
  std::vector<Item> items;
  items.reserve(scene.discs.size() + scene.distractors.size());
  for (size_t i = 0; i < scene.discs.size(); ++i) {
    if (!ValidateDisc(scene.discs[i], i).empty()) {
      if (first_band) ++counters_.objects_rejected;
      continue;
    }
    items.push_back({(R_CW * scene.discs[i].center_W + p_CW).norm(), static_cast<int>(i)});
  }
  for (size_t i = 0; i < scene.distractors.size(); ++i) {
    if (!ValidateDistractor(scene.distractors[i], i).empty()) {
      if (first_band) ++counters_.objects_rejected;
      continue;
    }
    items.push_back(
        {(R_CW * scene.distractors[i].center_W + p_CW).norm(), -static_cast<int>(i) - 1});
  }
  std::sort(items.begin(), items.end(), [](const Item& a, const Item& b) {
    return a.depth != b.depth ? a.depth > b.depth : a.index < b.index;
  });

  // Blends an object of 255 * reflectance obj[] with coverage a into pixel (u, v), using the
  // same gain and noise sample as the ground pass so a full-coverage pixel is exactly what the
  // ground pass would give for that reflectance.
  const uint8_t* gripper_mask = gripper->mask.empty() ? nullptr : gripper->mask.data();
  auto blend = [&](int u, int v, float a, const float obj[3]) {
    uint8_t* px = rgb->ptr<uint8_t>(v) + 3 * u;
    const int16_t* nz = im.noise.data() + im.row_noise_offset[v] + 3 * u;
    const float g = static_cast<float>(im.Gain(u, v)) * (1.0f / 256.0f);
    for (int c = 0; c < 3; ++c) {
      const float n = nz[c];
      const float under = px[c] - n;  // the ground's pre-noise value
      const float value = (1.0f - a) * under + a * obj[c] * g + n;
      px[c] = static_cast<uint8_t>(std::clamp(value, 0.0f, 255.0f) + 0.5f);
    }
  };

  // The band's view cone (the whole frame's for Render).
  Eigen::Vector3d cone[4] = {im.cone_normal_x[0], im.cone_normal_x[1]};
  {
    float y_min = im.row_y_min[v_begin];
    float y_max = im.row_y_max[v_begin];
    for (int v = v_begin; v < v_end; ++v) {
      y_min = std::min(y_min, im.row_y_min[v]);
      y_max = std::max(y_max, im.row_y_max[v]);
    }
    const double my = kConeMarginPx / camera_.fy;
    cone[2] = Eigen::Vector3d(0.0, -1.0, y_max + my).normalized();  // y <= y_max z
    cone[3] = Eigen::Vector3d(0.0, 1.0, -(y_min - my)).normalized();
  }
  // The disc outline's directions (a circumscribed 48-gon, so the box contains the whole rim).
  static const std::vector<Eigen::Vector2d> kCircle = [] {
    std::vector<Eigen::Vector2d> c;
    for (int k = 0; k < 48; ++k) {
      const double a = 2.0 * M_PI * k / 48.0;
      c.emplace_back(std::cos(a), std::sin(a));
    }
    return c;
  }();

  for (const Item& item : items) {
    Eigen::Vector3d c_C;
    Eigen::Vector3d n_C;
    Eigen::Vector3d e1_C;
    Eigen::Vector3d e2_C;
    Eigen::Vector3d refl;
    std::vector<Eigen::Vector3d> outline;  // local (a, b) outline points
    int kind = -1;                         // -1 disc, else Distractor::Kind
    double radius = 0.0;
    double half_l = 0.0;
    double half_w = 0.0;
    if (item.index >= 0) {
      const Disc& disc = scene.discs[item.index];
      LookupColor(disc.color, &refl);
      c_C = R_CW * disc.center_W + p_CW;
      n_C = R_CW * disc.normal_W.normalized();
      e1_C = n_C.unitOrthogonal();
      e2_C = n_C.cross(e1_C);
      radius = 0.5 * disc.diameter_m;
    } else {
      const Distractor& d = scene.distractors[-item.index - 1];
      LookupColor(d.color, &refl);
      kind = d.kind;
      c_C = R_CW * d.center_W + p_CW;
      n_C = R_CW.col(2);
      e1_C = R_CW * Eigen::Vector3d(std::cos(d.yaw_rad), std::sin(d.yaw_rad), 0.0);
      e2_C = R_CW * Eigen::Vector3d(-std::sin(d.yaw_rad), std::cos(d.yaw_rad), 0.0);
      if (d.kind == Distractor::kTriangle) {
        radius = d.size_m / (2.0 * std::sqrt(3.0));  // inradius
      } else {
        half_l = 0.5 * d.size_m;
        half_w = d.kind == Distractor::kSquare ? half_l : 0.5 * d.size_m * d.aspect;
      }
    }
    // Outside the (band's) view cone, its bounding sphere beyond one side plane: it covers no
    // pixel of the band, so it is skipped before its outline is projected.
    double bounding_radius = radius / std::cos(M_PI / 48.0);
    if (kind == Distractor::kTriangle) bounding_radius = 2.0 * radius;
    if (kind == Distractor::kSquare || kind == Distractor::kRectangle ||
        kind == Distractor::kStripe) {
      bounding_radius = std::hypot(half_l, half_w);
    }
    bool outside = false;
    for (const Eigen::Vector3d& n : cone) outside = outside || n.dot(c_C) < -bounding_radius;
    if (outside) continue;
    if (kind < 0) {
      const double r = radius / std::cos(M_PI / 48.0);
      for (const Eigen::Vector2d& c : kCircle) outline.emplace_back(r * c.x(), r * c.y(), 0.0);
    } else {
      std::vector<Eigen::Vector2d> corners;
      if (kind == Distractor::kTriangle) {
        for (int k = 0; k < 3; ++k) {
          const double a = 2.0 * M_PI * k / 3.0;
          corners.emplace_back(2.0 * radius * std::cos(a), 2.0 * radius * std::sin(a));
        }
      } else {
        corners = {{half_l, half_w}, {-half_l, half_w}, {-half_l, -half_w}, {half_l, -half_w}};
      }
      // Edges sampled densely: distortion bends straight edges slightly.
      for (size_t k = 0; k < corners.size(); ++k) {
        const Eigen::Vector2d& p0 = corners[k];
        const Eigen::Vector2d& p1 = corners[(k + 1) % corners.size()];
        for (int s = 0; s < 8; ++s) {
          const Eigen::Vector2d p = p0 + (p1 - p0) * (s / 8.0);
          outline.emplace_back(p.x(), p.y(), 0.0);
        }
      }
    }
    std::vector<Eigen::Vector3d> pts;
    pts.reserve(outline.size());
    for (const auto& o : outline) pts.push_back(c_C + o.x() * e1_C + o.y() * e2_C);
    const PixelBox box = BoxOfPoints(camera_, pts, 2);
    if (box.Empty()) continue;
    // Rows of the box in the band, and the signed distance one row beyond on each side (the
    // gradient's neighbours), so a band gives the same coverage as the whole frame.
    const int y_begin = std::max(box.v0, v_begin) - box.v0;
    const int y_end = std::min(box.v1 + 1, v_end) - box.v0;
    if (y_begin >= y_end) continue;
    const int sd_v0 = std::max(box.v0, v_begin - 1);
    const int sd_v1 = std::min(box.v1, v_end);
    const int bw = box.u1 - box.u0 + 1;
    const int bh = box.v1 - box.v0 + 1;
    im.sd.resize(static_cast<size_t>(bw) * bh);
    // Signed distance to the outline in the object's plane [m], positive inside.
    constexpr float kMiss = -1e6f;
    const double nc = n_C.dot(c_C);
    const double cos60 = 0.5;
    const double sin60 = std::sqrt(3.0) / 2.0;
    SdObject sdo{};
    for (int k = 0; k < 3; ++k) {
      sdo.n[k] = n_C[k];
      sdo.c[k] = c_C[k];
      sdo.e1[k] = e1_C[k];
      sdo.e2[k] = e2_C[k];
    }
    sdo.nc = nc;
    sdo.radius = radius;
    sdo.half_l = half_l;
    sdo.half_w = half_w;
    sdo.cos60 = cos60;
    sdo.sin60 = sin60;
    sdo.kind = kind;
    // AVX2: four pixels at a time, the same floats; the rest of the row below.
    const int vector_px = im.avx2 ? bw / 4 * 4 : 0;
    for (int v = sd_v0; v <= sd_v1; ++v) {
      float* sd_row = im.sd.data() + static_cast<size_t>(v - box.v0) * bw;
      if (vector_px > 0) {
        SignedDistanceAvx2(rays + 2ull * (static_cast<size_t>(v) * w + box.u0), vector_px, sdo,
                           kMiss, sd_row);
      }
      for (int u = box.u0 + vector_px; u <= box.u1; ++u) {
        const size_t p = 2ull * (static_cast<size_t>(v) * w + u);
        const Eigen::Vector3d r(rays[p], rays[p + 1], 1.0);
        const double denom = n_C.dot(r);
        float sd = kMiss;
        if (std::abs(denom) > 1e-12) {
          const double t = nc / denom;
          if (t > 0.0) {
            const Eigen::Vector3d q = t * r - c_C;
            const double a = e1_C.dot(q);
            const double b = e2_C.dot(q);
            double dist;
            if (kind < 0) {
              dist = radius - std::sqrt(a * a + b * b);
            } else if (kind == Distractor::kTriangle) {
              // Equilateral triangle, vertex along +a: outward edge normals at 180 and +-60 deg.
              dist = std::min(
                  {radius + a, radius - (cos60 * a + sin60 * b), radius - (cos60 * a - sin60 * b)});
            } else {
              dist = std::min(half_l - std::abs(a), half_w - std::abs(b));
            }
            sd = static_cast<float>(dist);
          }
        }
        sd_row[u - box.u0] = sd;
      }
    }
    const float obj[3] = {static_cast<float>(255.0 * refl.x()),
                          static_cast<float>(255.0 * refl.y()),
                          static_cast<float>(255.0 * refl.z())};
    // Coverage = clamp(0.5 + sd / |grad sd|): the signed distance in pixels, the gradient by
    // central differences (one-sided at the box border). Unbiased for area and centroid.
    for (int y = y_begin; y < y_end; ++y) {
      const float* row = im.sd.data() + static_cast<size_t>(y) * bw;
      const float* up = im.sd.data() + static_cast<size_t>(std::max(y - 1, 0)) * bw;
      const float* dn = im.sd.data() + static_cast<size_t>(std::min(y + 1, bh - 1)) * bw;
      const float dy_scale = (y > 0 && y < bh - 1) ? 0.5f : 1.0f;
      for (int x = 0; x < bw; ++x) {
        const float s = row[x];
        if (s == kMiss) continue;
        const int xl = std::max(x - 1, 0);
        const int xr = std::min(x + 1, bw - 1);
        // Central difference / 2 (one-sided / 1 at the box border): scaling by 0.5 is exact, so
        // the same float as the division it replaces.
        const float gx = xr - xl == 2 ? (row[xr] - row[xl]) * 0.5f : row[xr] - row[xl];
        const float gy = (dn[x] - up[x]) * dy_scale;
        const float g2 = gx * gx + gy * gy;
        float a;
        if (g2 > 0.0f && g2 < 1e10f && s * s > 0.3f * g2) {
          // |s / g| > 0.54: fully inside (0.5 + s / g > 1) or outside (< 0), decided without
          // the square root and the division; the same a as the general case below.
          a = s > 0.0f ? 1.0f : 0.0f;
        } else {
          const float g = std::sqrt(g2);
          if (g > 0.0f && std::isfinite(g) && g < 1e5f) {
            a = std::clamp(0.5f + s / g, 0.0f, 1.0f);
          } else {
            a = s > 0.0f ? 1.0f : 0.0f;
          }
        }
        if (a <= 0.0f) continue;
        if (gripper_mask && gripper_mask[static_cast<size_t>(box.v0 + y) * w + box.u0 + x]) {
          continue;
        }
        blend(box.u0 + x, box.v0 + y, a, obj);
      }
    }
  }

  // ---- Gripper (nearest, fixed in the camera frame). ----
  for (const auto& px : gripper->edges) {
    if (px.v >= v_begin && px.v < v_end) blend(px.u, px.v, px.coverage, px.rgb);
  }

  if (first_band) ++counters_.frames_rendered;
  return true;
}

}  // namespace sim
}  // namespace magpie
