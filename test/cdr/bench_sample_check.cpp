// What the receive-side guard costs: deserialising a sample with the generated type alone and
// through GuardedType (its SampleCheck first), side by side on the same bytes.
//   build/bin/magpie_bench_sample_check --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cstring>
#include <memory>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "magpie/runtime/guarded_type.hpp"
#include "magpie_msgs/msg/agent_state.hpp"
#include "magpie_msgs/msg/object_tracks.hpp"
#include "nav_msgs/msg/odometry.hpp"
#include "sensor_msgs/msg/image.hpp"

namespace {

namespace rtps = eprosima::fastrtps::rtps;

template <class T>
std::unique_ptr<rtps::SerializedPayload_t> Payload(T& msg) {
  typename magpie::msgs::PubSubTypeOf<T>::type type;
  auto p = std::make_unique<rtps::SerializedPayload_t>(type.getSerializedSizeProvider(&msg)());
  type.serialize(&msg, p.get());
  return p;
}

magpie_msgs::msg::AgentState MakeAgentState() {
  magpie_msgs::msg::AgentState s;
  s.agent_id("mav1");
  s.header().frame_id("world");
  s.claim_color("red");
  return s;
}
magpie_msgs::msg::ObjectTracks MakeTracks() {
  magpie_msgs::msg::ObjectTracks t;
  t.header().frame_id("world");
  t.tracks().resize(64);
  for (auto& k : t.tracks()) k.color("red");
  return t;
}
nav_msgs::msg::Odometry MakeOdometry() {
  nav_msgs::msg::Odometry o;
  o.header().frame_id("world");
  o.child_frame_id("base_link");
  return o;
}
sensor_msgs::msg::Image MakeImage() {
  sensor_msgs::msg::Image m;
  m.width(2048);
  m.height(1536);
  m.step(2048);
  m.encoding("mono8");
  m.data().assign(2048 * 1536, 7);
  return m;
}

// guarded = false: the generated type alone; true: through GuardedType.
template <class T, T (*Make)()>
void Deserialize(benchmark::State& state) {
  T msg = Make();
  auto payload = Payload(msg);
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type =
      std::make_unique<typename magpie::msgs::PubSubTypeOf<T>::type>();
  if (state.range(0) != 0) type = std::make_unique<magpie::runtime::GuardedType>(std::move(type));
  T out;
  for (auto _ : state) {
    if (!type->deserialize(payload.get(), &out)) state.SkipWithError("rejected");
    benchmark::DoNotOptimize(out);
  }
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations()) * payload->length);
}

BENCHMARK_TEMPLATE(Deserialize, magpie_msgs::msg::AgentState, MakeAgentState)->ArgName("guarded")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(Deserialize, nav_msgs::msg::Odometry, MakeOdometry)->ArgName("guarded")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(Deserialize, magpie_msgs::msg::ObjectTracks, MakeTracks)->ArgName("guarded")->Arg(0)->Arg(1);
BENCHMARK_TEMPLATE(Deserialize, sensor_msgs::msg::Image, MakeImage)->ArgName("guarded")->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
