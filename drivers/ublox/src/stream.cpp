#include "magpie/ublox/stream.hpp"

namespace magpie::ublox {

void UbxStream::Feed(const uint8_t* data, size_t n, int64_t arrival_ns, std::vector<GnssFix>* fixes,
                     std::vector<Ack>* acks) {
  arrival_ns_ = arrival_ns;
  fixes_ = fixes;
  acks_ = acks;
  if (!on_frame_) {
    on_frame_ = [this](const FrameView& f) {
      if (f.cls == NavPvt::kClass && f.id == NavPvt::kId) {
        NavPvt m;
        if (Decode(f, &m, &why_) != DecodeStatus::kOk) {
          ++counters_.rejected_pvt;
          last_rejection_ = why_;
          return;
        }
        ++counters_.nav_pvt;
        assembler_.Add(m, arrival_ns_, fixes_);
      } else if (f.cls == NavHpposllh::kClass && f.id == NavHpposllh::kId) {
        NavHpposllh m;
        if (Decode(f, &m, &why_) != DecodeStatus::kOk) {
          ++counters_.rejected_hppos;
          last_rejection_ = why_;
          return;
        }
        ++counters_.nav_hpposllh;
        assembler_.Add(m, arrival_ns_, fixes_);
      } else if (f.cls == Ack::kClass && (f.id == Ack::kIdAck || f.id == Ack::kIdNak)) {
        Ack a;
        if (Decode(f, &a, &why_) != DecodeStatus::kOk) {
          ++counters_.rejected_ack;
          last_rejection_ = why_;
          return;
        }
        ++(a.ack ? counters_.acks : counters_.naks);
        if (acks_) acks_->push_back(a);
      } else {
        ++counters_.other_frames;
      }
    };
  }
  parser_.Feed(data, n, on_frame_);
}

void UbxStream::Reset() {
  parser_.Reset();
  assembler_.Reset();
}

StreamCounters UbxStream::counters() const {
  StreamCounters c = counters_;
  c.parser = parser_.counters();
  c.assembler = assembler_.counters();
  return c;
}

}  // namespace magpie::ublox
