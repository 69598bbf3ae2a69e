// Fast renderer of the downward RGB camera: a procedural textured ground plane (z = 0 in W),
// coloured discs and distractor shapes in true perspective through the lens distortion, the
// gripper where it really appears, vignetting, exposure and per-pixel noise.
//
// Frames: W is the world (ENU, metres), C the camera optical frame (z forward, x right, y down);
// T_WC maps points from C to W (p_W = T_WC * p_C). Images are CV_8UC3 in RGB order.
// The renderer never reads a detection result: it sees only the true scene and the true pose.
#ifndef MAGPIE_SIM_RENDERER_HPP_
#define MAGPIE_SIM_RENDERER_HPP_

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "magpie/sim/camera_model.hpp"

namespace magpie {
namespace sim {

// ---- Colours ----------------------------------------------------------------------------------
// Every colour is a named RGB reflectance in 0..1 (the 8-bit value it takes under exposure gain
// 1 without vignetting is 255 * reflectance). The one table is ColorTable(); docs/renderer.md
// lists it.
struct NamedColor {
  const char* name;
  double r, g, b;  // reflectance 0..1
};
const std::vector<NamedColor>& ColorTable();
// False (and *rgb untouched) for an unknown name. Names are lower case, e.g. "red", "dark_grey".
bool LookupColor(const std::string& name, Eigen::Vector3d* rgb);

// ---- Scene ------------------------------------------------------------------------------------
// A flat disc (the challenge objects): on the ground (center_W.z() == 0) or lifted (carried),
// of any orientation. Both faces have the same colour.
struct Disc {
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();   // [m]
  double diameter_m = 0.2;                              // [m], 0.001..10
  Eigen::Vector3d normal_W = Eigen::Vector3d::UnitZ();  // any non-zero vector, normalized inside
  std::string color = "red";                            // a ColorTable() name
};

// A flat shape lying on the horizontal plane z = center_W.z() (painted marks, boards, litter).
struct Distractor {
  enum Kind { kSquare, kRectangle, kTriangle, kStripe };
  Kind kind = kSquare;
  Eigen::Vector3d center_W = Eigen::Vector3d::Zero();  // [m] centre (triangle: centroid)
  // [m], 0.001..100: square side; rectangle and stripe length (along yaw); triangle side
  // (equilateral, one vertex pointing along yaw).
  double size_m = 0.2;
  // Width / length for kRectangle and kStripe (0.001..1); unused for kSquare and kTriangle.
  double aspect = 0.5;
  double yaw_rad = 0.0;  // [rad] rotation about W z of the shape's length axis from W x
  std::string color = "white";

  // Distractor of kind kStripe with the conventional thin aspect.
  static Distractor Stripe(const Eigen::Vector3d& center_W, double length_m, double width_m,
                           double yaw_rad, const std::string& color);
};

struct Scene {
  std::vector<Disc> discs;
  std::vector<Distractor> distractors;
};

// Empty when every object is valid, otherwise the first problem, naming the object and field.
// Render() skips (and counts) invalid objects; it never fails a frame because of one.
std::string ValidateScene(const Scene& scene);

// ---- Options ----------------------------------------------------------------------------------
// The gripper below the MAV as seen by the camera, in the camera optical frame C: the round
// electropermanent magnet (a cylinder whose lower face is the contact face) on a thin shaft that
// goes up along -axis_C into the body. The defaults match sim/world's defaults (camera optical
// centre at p_BC = (0.10, 0, -0.10) m, magnet face at p_BG = (0, 0, -0.32) m in the body, nadir
// mounting with image up = body forward): the face is 0.22 m below the camera and 0.10 m
// towards +y_C (image bottom), so the magnet appears near the bottom of the image and the shaft
// leaves through the bottom border. A retractable shaft is rendered per frame by
// Render(..., gripper_retraction_m): the whole gripper moves up by that much along -axis_C.
struct GripperGeometry {
  Eigen::Vector3d magnet_face_C{0.0, 0.10, 0.22};  // [m] centre of the lower (contact) face
  Eigen::Vector3d axis_C{0.0, 0.0, 1.0};           // shaft direction, body -> face (normalized)
  double magnet_radius_m = 0.035;                  // [m], 0.001..0.5
  double magnet_height_m = 0.04;                   // [m], 0.001..0.5, along the axis
  double shaft_radius_m = 0.012;                   // [m], 0.001..0.5
  double shaft_length_m = 0.18;                    // [m], 0.001..2, above the magnet
  std::string shaft_color = "dark_grey";
  std::string magnet_color = "metal";
};

struct RenderOptions {
  // Fractional light loss at the image corners, 0..0.95. Gain V = 1 - s * rho^2 with rho the
  // distance from the principal point divided by the distance to the farthest image corner.
  double vignetting_strength = 0.35;
  double noise_sigma = 2.0;    // [8-bit levels] additive Gaussian noise std, 0..40
  double exposure_gain = 1.0;  // pixel = 255 * gain * V * reflectance (+ noise), 0.05..8
  // [m] edge of one finest ground texel, 0.0005..1. The texture tile has kTextureSize texels,
  // so the ground pattern repeats every kTextureSize * ground_texel_m metres.
  double ground_texel_m = 0.01;
  std::string ground_color = "sand";  // a ColorTable() name ("sand", "asphalt", "grass", ...)
  double ground_contrast = 0.15;      // relative std of the ground luminance texture, 0..1
  uint64_t ground_seed = 1;           // seed of the procedural ground texture
  std::string sky_color = "sky";      // where a pixel's ray misses the ground
  bool gripper_visible = true;
  GripperGeometry gripper;
  // The widest kernels the renderer may use; it picks the widest the CPU has up to this (x86-64:
  // SSE2 always; AVX2; AVX-512 BW + VBMI). Every level gives the same bytes (tested), only the
  // speed differs: lower it to compare, or on a CPU whose wide units slow it down.
  enum class Simd { kSse2, kAvx2, kAvx512 };
  Simd max_simd = Simd::kAvx512;

  static constexpr int kTextureLog2 = 10;                 // log2 of kTextureSize (<= 10)
  static constexpr int kTextureSize = 1 << kTextureLog2;  // texels per side of the finest tile

  // Empty when valid, otherwise the first bad field with its expected range.
  std::string Validate() const;
  bool IsValid() const { return Validate().empty(); }
};

// Counters of everything Render() rejected (never crashes on bad input).
struct RenderCounters {
  uint64_t frames_rendered = 0;
  uint64_t frames_rejected = 0;   // non-finite pose, camera at or below the ground, null image
  uint64_t objects_rejected = 0;  // invalid discs / distractors skipped, bad retraction values
};

// ---- Renderer ---------------------------------------------------------------------------------
// Construct once per camera (the per-pixel ray map is cached and shared between renderers of the
// same camera model); Render() is then cheap. Not thread-safe per instance; use one per thread.
class Renderer {
public:
  // Throws std::invalid_argument with the Validate() message when camera or options are invalid.
  Renderer(const CameraModel& camera, const RenderOptions& options);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Renders the view from pose T_WC into *rgb (CV_8UC3, RGB; reallocated only when its size or
  // type differ, so an ROI of a larger image keeps its surroundings untouched). frame_seed picks
  // the noise; the same (pose, scene, seed) gives identical bytes. Returns false (and leaves a
  // black image, counting the frame as rejected) for a non-finite pose or a camera at or below
  // z = 0.
  // gripper_retraction_m [m], 0..0.5: how far the shaft is pushed up (the gripper moves by that
  // along -axis_C); the gripper's image is precomputed per retraction (1 mm steps, cached).
  bool Render(const Eigen::Isometry3d& T_WC, const Scene& scene, uint64_t frame_seed, cv::Mat* rgb,
              double gripper_retraction_m = 0.0);

  // Renders only rows [v_begin, v_end) of that frame, the same bytes there as Render(); the
  // other rows of *rgb are left as they are (it is still (re)allocated to the frame's size like
  // in Render(), so pass the whole frame). Several threads, each with its own Renderer of the
  // same camera and options, can so share one frame in disjoint bands. A frame rendered in
  // bands is counted (frames_rendered, frames_rejected, objects_rejected) once, by the band
  // holding row 0. A bad range (v_begin < 0, v_end > height, v_begin >= v_end) renders
  // nothing, counts a rejected frame and returns false.
  bool RenderRows(const Eigen::Isometry3d& T_WC, const Scene& scene, uint64_t frame_seed,
                  cv::Mat* rgb, double gripper_retraction_m, int v_begin, int v_end);

  // World point on the ground plane seen at pixel (u, v): exact (ray map + intersection) or as
  // the ground pass approximates it (block-wise interpolation of the exact ground points at a
  // 16 px node grid). False when the ray misses the ground. For tests and documentation.
  bool GroundPointAtPixel(const Eigen::Isometry3d& T_WC, double u, double v, bool interpolated,
                          Eigen::Vector2d* p_W) const;

  const CameraModel& camera() const { return camera_; }
  const RenderOptions& options() const { return options_; }
  const RenderCounters& counters() const { return counters_; }

  static constexpr int kBlockPx = 16;  // ground interpolation block [px]

private:
  struct Impl;
  CameraModel camera_;
  RenderOptions options_;
  RenderCounters counters_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sim
}  // namespace magpie

#endif  // MAGPIE_SIM_RENDERER_HPP_
