// magpie_recorder: the recorder loaded into a MAV's container (docs/recording.md). It records
// the agent's own topics and the team topics (all_agents: every agent's) into an MCAP file, on
// its own participant in the container's process (intra-process delivery from the container's
// writers: no second network hop) and its own threads (never the executor's). Log times are
// the container's clock by default (simulated time in a simulation), so a replay on the log
// clock reproduces the run's instants.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "magpie/recording/recorder.hpp"
#include "magpie/runtime/component.hpp"

namespace magpie::recording {

class RecorderComponent : public runtime::Component {
 public:
  const Recorder* recorder() const { return recorder_.get(); }

 protected:
  runtime::CallbackReturn OnConfigure() override;
  runtime::CallbackReturn OnActivate() override;
  runtime::CallbackReturn OnDeactivate() override;
  runtime::CallbackReturn OnCleanup() override;

 private:
  RecorderOptions options_;
  std::unique_ptr<Recorder> recorder_;
  int activations_ = 0;  // a later activation records to <stem>_<n>.mcap
  std::vector<std::string> wait_for_topics_;
  double wait_for_topics_s_ = 10.0;
};

}  // namespace magpie::recording
