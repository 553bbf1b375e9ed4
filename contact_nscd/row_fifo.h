// A FIFO of row indices in a ring buffer of fixed capacity (each row is in it at most once, so
// capacity n_rows never overflows): the queue of the region-parallel queue solver and of the
// position correction. RowRing is the same FIFO over a buffer it does not own, its head and
// count held by value: a drain works on one in locals (registers, not stores at every pop), the
// serial queue solver's over its own buffer, a region's over its RowFifo (written back after).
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

struct RowFifo {
  std::vector<Index> buf;
  std::size_t head = 0, count = 0;
  void reset(std::size_t n) {
    buf.resize(std::max<std::size_t>(n, 1));
    head = count = 0;
  }
  void push(Index r) {
    std::size_t tail = head + count;
    if (tail >= buf.size()) tail -= buf.size();
    buf[tail] = r;
    ++count;
  }
  Index pop() {
    Index r = buf[head];
    if (++head == buf.size()) head = 0;
    --count;
    return r;
  }
  /// The row k places behind the head (k < count).
  Index peek(std::size_t k) const {
    std::size_t i = head + k;
    if (i >= buf.size()) i -= buf.size();
    return buf[i];
  }
  bool empty() const { return count == 0; }
  /// This FIFO as a RowRing (for a drain), and the ring's head and count taken back after.
  RowRing ring() { return RowRing{buf.data(), buf.size(), head, count}; }
  void take(const RowRing& r) {
    head = r.head;
    count = r.count;
  }
};

}  // namespace sortflow::nscd
