// RenderPool: renders a round of camera frames (one per agent, all of the same world instant)
// in bands of rows, on worker threads and on the thread that waits for them.
//
// Each thread has its own Renderer of the same camera and options, and a band gives the same
// bytes whichever thread renders it (Renderer::RenderRows), so the frames are identical to
// Renderer::Render() and independent of the scheduling: a simulation stays deterministic.
//
//   RenderPool pool(camera, options, /*workers=*/2, /*bands_per_frame=*/4);
//   pool.Start(scene, {{T_WC_0, seed_0, view_0, retraction_0}, ...});  // workers begin
//   ... step the world meanwhile ...
//   pool.Finish();  // this thread renders the bands left, then waits for the workers'
//
// Why bands: three frames on two cores as whole frames leave one core idle for a third of the
// round; twelve bands keep both busy (docs/renderer.md, "Rendering in the simulator").
#pragma once

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "magpie/sim/camera_model.hpp"
#include "magpie/sim/renderer.hpp"

namespace magpie {
namespace sim {

class RenderPool {
public:
  struct Frame {
    Eigen::Isometry3d T_WC = Eigen::Isometry3d::Identity();
    uint64_t seed = 0;
    cv::Mat image;  // the destination, camera size, CV_8UC3 (a view of the caller's buffer)
    double gripper_retraction_m = 0.0;
  };

  // workers >= 0 threads besides the caller of Finish(); bands_per_frame in [1, camera height].
  // Throws std::invalid_argument for invalid camera / options (Renderer's message) or counts.
  RenderPool(const CameraModel& camera, const RenderOptions& options, int workers,
             int bands_per_frame);
  ~RenderPool();  // finishes a pending round, then joins the workers
  RenderPool(const RenderPool&) = delete;
  RenderPool& operator=(const RenderPool&) = delete;

  // Starts a round: every frame rendered from `scene`. A pending round is finished first. The
  // frames' images must stay valid until Finish() returns; an image of the wrong size or type
  // is skipped and counted (frames_skipped), never reallocated.
  void Start(const Scene& scene, std::vector<Frame> frames);
  // Renders on this thread until no band is left, then waits for the workers' bands. No-op
  // when no round is pending.
  void Finish();
  bool pending() const { return pending_; }

  int workers() const { return static_cast<int>(threads_.size()); }
  // Bands actually used: whole 16-row node cells where a band has that many rows, so rounding
  // can leave fewer than asked (7 asked of 240 rows: 5 bands of 48 rows).
  int bands_per_frame() const { return bands_; }
  // Sums over the threads' renderers (a frame counts once). Read them when no round is pending
  // (the workers write them while one is).
  RenderCounters counters() const;
  uint64_t frames_skipped() const { return frames_skipped_; }

private:
  void WorkerLoop(int index);
  // Takes and renders bands with renderer `index` until none is left in this round.
  void RenderBands(int index);

  CameraModel camera_;
  int bands_ = 1;
  int band_rows_ = 1;
  std::vector<std::unique_ptr<Renderer>> renderers_;  // one per worker, then the caller's
  std::vector<std::thread> threads_;

  // The round: read-only while it is pending.
  Scene scene_;
  std::vector<Frame> frames_;
  bool pending_ = false;
  uint64_t frames_skipped_ = 0;

  std::mutex mutex_;
  std::condition_variable work_cv_;
  std::condition_variable done_cv_;
  uint64_t round_ = 0;  // incremented by Start; workers wait for a new value
  int next_task_ = 0;   // next band to take (frame = task / bands_, band = task % bands_)
  int num_tasks_ = 0;
  int tasks_done_ = 0;
  bool stop_ = false;
};

}  // namespace sim
}  // namespace magpie
