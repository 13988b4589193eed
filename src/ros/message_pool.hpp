// Recycled output messages. The nodelet publishes each output as a boost::shared_ptr (zero-copy
// to subscribers in the same process); building a fresh multi-MB message per cloud costs its
// allocation and the page faults of writing it. A MessagePool keeps the last few messages of
// one output and hands one out again only when the pool is its only owner: nobody else holds
// it, neither a subscriber (its ConstPtr) nor roscpp (an intra-process subscriber's queue
// keeps a reference until the callback ran; a remote subscriber's bytes were serialized inside
// publish()). A message somebody still holds is never written again: a new one is made.
#pragma once

#include <array>
#include <cstddef>

#include <boost/make_shared.hpp>
#include <boost/shared_ptr.hpp>

namespace hfsd {

/// Not thread-safe: the caller serialises acquire() (the nodelet builds under its state mutex).
/// Holders elsewhere may drop their references at any time: use_count() is read with acquire
/// ordering (boost's atomic counts), so their last reads of a message happen before it is
/// written again.
template <typename M>
class MessagePool {
 public:
  static constexpr std::size_t kSlots = 4;

  /// A message for the next cloud: one of the pool's that nobody else holds (its previous
  /// contents still in it: the builder overwrites every field), else a new one (in an empty
  /// slot, or in place of the slot next in turn, whose holders keep theirs alive).
  boost::shared_ptr<M> acquire() {
    for (boost::shared_ptr<M>& slot : slots_) {
      if (slot && slot.use_count() == 1) {
        ++reused_;
        return slot;
      }
    }
    boost::shared_ptr<M>* target = nullptr;
    for (boost::shared_ptr<M>& slot : slots_) {
      if (!slot) {
        target = &slot;
        break;
      }
    }
    if (!target) {
      target = &slots_[next_];
      next_ = (next_ + 1) % kSlots;
    }
    *target = boost::make_shared<M>();
    ++made_;
    return *target;
  }

  std::size_t made() const { return made_; }      ///< messages made so far
  std::size_t reused() const { return reused_; }  ///< acquires that recycled one
  /// Forgets every message (holders keep theirs): the memory of an output nobody wants.
  void clear() { slots_ = {}; }

 private:
  std::array<boost::shared_ptr<M>, kSlots> slots_;
  std::size_t next_ = 0;
  std::size_t made_ = 0, reused_ = 0;
};

}  // namespace hfsd
