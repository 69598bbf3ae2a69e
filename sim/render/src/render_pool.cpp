#include "magpie/sim/render_pool.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace magpie {
namespace sim {

RenderPool::RenderPool(const CameraModel& camera, const RenderOptions& options, int workers,
                       int bands_per_frame)
    : camera_(camera) {
  if (workers < 0 || workers > 64) {
    throw std::invalid_argument("RenderPool: workers must be in [0, 64], got " +
                                std::to_string(workers));
  }
  if (bands_per_frame < 1 || bands_per_frame > camera.height) {
    throw std::invalid_argument("RenderPool: bands_per_frame must be in [1, camera height " +
                                std::to_string(camera.height) + "], got " +
                                std::to_string(bands_per_frame));
  }
  // Bands of whole 16-row node cells where possible (no walk restarted inside a cell).
  band_rows_ = (camera.height + bands_per_frame - 1) / bands_per_frame;
  if (band_rows_ >= Renderer::kBlockPx) {
    band_rows_ = (band_rows_ + Renderer::kBlockPx - 1) / Renderer::kBlockPx * Renderer::kBlockPx;
  }
  bands_ = (camera.height + band_rows_ - 1) / band_rows_;  // rounding up can leave fewer
  for (int i = 0; i <= workers; ++i)
    renderers_.push_back(std::make_unique<Renderer>(camera, options));
  try {
    for (int i = 0; i < workers; ++i) threads_.emplace_back([this, i] { WorkerLoop(i); });
  } catch (...) {  // a thread could not be started: stop the others before giving up
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    work_cv_.notify_all();
    for (auto& t : threads_) t.join();
    throw;
  }
}

RenderPool::~RenderPool() {
  Finish();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  work_cv_.notify_all();
  for (auto& t : threads_) t.join();
}

void RenderPool::Start(const Scene& scene, std::vector<Frame> frames) {
  Finish();
  scene_ = scene;
  frames_.clear();
  for (Frame& f : frames) {
    if (f.image.rows != camera_.height || f.image.cols != camera_.width ||
        f.image.type() != CV_8UC3) {
      ++frames_skipped_;
      continue;
    }
    frames_.push_back(std::move(f));
  }
  pending_ = true;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    next_task_ = 0;
    tasks_done_ = 0;
    num_tasks_ = static_cast<int>(frames_.size()) * bands_;
    ++round_;
  }
  work_cv_.notify_all();
}

void RenderPool::Finish() {
  if (!pending_) return;
  RenderBands(static_cast<int>(renderers_.size()) - 1);
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [this] { return tasks_done_ == num_tasks_; });
  pending_ = false;
}

void RenderPool::RenderBands(int index) {
  Renderer& renderer = *renderers_[index];
  for (;;) {
    int task;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (next_task_ >= num_tasks_) return;
      task = next_task_++;
    }
    Frame& f = frames_[task / bands_];
    const int v0 = (task % bands_) * band_rows_;
    const int v1 = std::min(v0 + band_rows_, camera_.height);
    renderer.RenderRows(f.T_WC, scene_, f.seed, &f.image, f.gripper_retraction_m, v0, v1);
    bool all_done;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      all_done = ++tasks_done_ == num_tasks_;
    }
    if (all_done) done_cv_.notify_all();
  }
}

void RenderPool::WorkerLoop(int index) {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      work_cv_.wait(lock, [&] { return stop_ || round_ != seen; });
      if (stop_) return;
      seen = round_;
    }
    RenderBands(index);
  }
}

RenderCounters RenderPool::counters() const {
  RenderCounters sum;
  for (const auto& r : renderers_) {
    sum.frames_rendered += r->counters().frames_rendered;
    sum.frames_rejected += r->counters().frames_rejected;
    sum.objects_rejected += r->counters().objects_rejected;
  }
  return sum;
}

}  // namespace sim
}  // namespace magpie
