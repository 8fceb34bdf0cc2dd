// FrameIdTracker: unwraps a camera's frame (block) ids into a continuous count and counts dropped and late frames.
#pragma once

#include <cstdint>

namespace mmc::capture {

/// Follows the frame ids of one camera. GigE Vision 1.x block ids are 16 bit and never 0: 1, 2, ..., 65535, then
/// 1 again (GigE Vision 2.0, section 13.1, "block_id ... wraps around to 1"), so consecutive ids differ by 1 modulo
/// 65535 on the range 1..65535. Aravis's fake camera starts at 65401 to exercise this. Ids larger than 65535 (the
/// 64-bit ids of GigE Vision 2 extended mode) switch the tracker to unwrapped 64-bit counting.
///
/// An id ahead of the newest one by d (modulo the wrap, d < half the range) is a new frame after d - 1 dropped
/// ones; an id behind it (or equal) is a late frame: it arrived after a newer one (if it was counted as dropped it
/// no longer is). The unwrapped index of the first frame is 0.
class FrameIdTracker {
 public:
  static constexpr std::uint64_t kMaxId16 = 65535;

  /// What one id was.
  enum class Kind {
    kNext,       ///< the expected next frame (or the first)
    kAfterDrop,  ///< a new frame after a gap of dropped frames
    kLate,       ///< behind the newest frame: out of order or a duplicate
  };

  struct Result {
    Kind kind = Kind::kNext;
    std::int64_t index = 0;   ///< the unwrapped frame index (0 for the first frame seen)
    std::int64_t gap = 0;     ///< frames dropped before this one (kAfterDrop)
  };

  /// Takes the next id. Ids of 0 are not valid GigE Vision ids; they are counted as late and otherwise ignored.
  Result add(std::uint64_t id) {
    Result r;
    if (id > kMaxId16) wide_ = true;
    if (count_ == 0 || (id == 0 && !wide_)) {
      if (id == 0 && !wide_) {
        ++late_;
        r.kind = Kind::kLate;
        r.index = newest_index_;
        return r;
      }
      first_id_ = id;
      newest_id_ = id;
      newest_index_ = 0;
      ++count_;
      return r;
    }
    const std::int64_t d = difference(id, newest_id_);
    if (d > 0) {
      r.index = newest_index_ + d;
      r.gap = d - 1;
      r.kind = d == 1 ? Kind::kNext : Kind::kAfterDrop;
      dropped_ += d - 1;
      newest_index_ = r.index;
      newest_id_ = id;
    } else {
      r.kind = Kind::kLate;
      r.index = newest_index_ + d;
      ++late_;
      if (d < 0 && dropped_ > 0) --dropped_;  // a frame counted as dropped arrived after all
    }
    ++count_;
    return r;
  }

  std::int64_t frames() const { return count_; }     ///< ids taken (late ones included)
  std::int64_t dropped() const { return dropped_; }  ///< ids skipped and not (yet) seen late
  std::int64_t late() const { return late_; }        ///< ids that came behind a newer one
  std::uint64_t firstId() const { return first_id_; }
  std::uint64_t newestId() const { return newest_id_; }
  std::int64_t newestIndex() const { return newest_index_; }

  /// id - reference, modulo the 16-bit wrap on 1..65535, in (-32767, 32767]; plain difference for 64-bit ids.
  static std::int64_t difference16(std::uint64_t id, std::uint64_t reference) {
    const std::int64_t range = static_cast<std::int64_t>(kMaxId16);
    std::int64_t d = (static_cast<std::int64_t>(id) - static_cast<std::int64_t>(reference)) % range;
    if (d < 0) d += range;
    if (d > range / 2) d -= range;
    return d;
  }

 private:
  std::int64_t difference(std::uint64_t id, std::uint64_t reference) const {
    if (wide_) return static_cast<std::int64_t>(id - reference);
    return difference16(id, reference);
  }

  bool wide_ = false;
  std::int64_t count_ = 0, dropped_ = 0, late_ = 0;
  std::uint64_t first_id_ = 0, newest_id_ = 0;
  std::int64_t newest_index_ = 0;
};

}  // namespace mmc::capture
