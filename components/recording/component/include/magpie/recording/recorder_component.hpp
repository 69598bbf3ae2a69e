// magpie_recorder: the recorder loaded into a MAV's container (docs/recording.md). It records
// the agent's own topics and the team topics (all_agents: every agent's) into an MCAP file, on
// its own participant in the container's process (intra-process delivery from the container's
// writers: no second network hop) and its own threads (never the executor's).
#pragma once

#include <memory>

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
};

}  // namespace magpie::recording
