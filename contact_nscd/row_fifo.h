// A FIFO of row indices in a ring buffer of fixed capacity (each row is in it at most once, so
// capacity n_rows never overflows): the queue of the region-parallel queue solver and of the
// position correction (RowFifo), and of the serial queue solver (a RowRing over its own work
// array). RowRing does not own its buffer and holds its head and count by value: a drain works
// on one in locals (registers, not stores at every pop), a region's drain on a copy of its
// RowFifo's (written back after).
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "core/types.h"

namespace sortflow::nscd {

struct RowRing {
  Index* buf;
  std::size_t cap, head = 0, count = 0;
  /// The buffer slot k places behind the head (k <= count).
  std::size_t slot(std::size_t k) const {
    std::size_t i = head + k;
    if (i >= cap) i -= cap;
    return i;
  }
  void push(Index r) {
    buf[slot(count)] = r;
    ++count;
  }
  /// push(r) unless queued[r], and mark r queued, without a branch on it (in a fluidised bed
  /// it is not predictable: the neighbour loops were ~1/5 of the drain): the tail slot is
  /// always written and taken only when r was not queued, so the ring needs one slot more
  /// than the rows it can hold.
  [[gnu::always_inline]] void push_unqueued(Index r, char* queued) {
    buf[slot(count)] = r;
    count += !queued[r];
    queued[r] = 1;
  }
  Index pop() {
    const Index r = buf[head];
    head = head + 1 == cap ? 0 : head + 1;
    --count;
    return r;
  }
  /// The row k places behind the head (k < count).
  Index peek(std::size_t k) const { return buf[slot(k)]; }
  bool empty() const { return count == 0; }
};

/// A RowRing over a buffer of its own (moved, not copied: the ring points into the buffer).
struct RowFifo : RowRing {
  RowFifo() : RowRing{nullptr, 0} {}
  RowFifo(RowFifo&&) = default;
  RowFifo& operator=(RowFifo&&) = default;
  void reset(std::size_t n) {
    storage_.resize(std::max<std::size_t>(n, 1));
    buf = storage_.data();
    cap = storage_.size();
    head = count = 0;
  }
  /// This FIFO's ring (for a drain, which keeps it in locals), and its head and count taken
  /// back after.
  RowRing ring() const { return *this; }
  void take(const RowRing& r) {
    head = r.head;
    count = r.count;
  }

 private:
  std::vector<Index> storage_;
};

}  // namespace sortflow::nscd
