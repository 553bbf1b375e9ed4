// A FIFO of row indices in a ring buffer of fixed capacity (each row is in it at most once, so
// capacity n_rows never overflows): the queue of the queue solver's drains and of the position
// correction.
//
// RowRing is the buffer and its FIFO operations on a head and a count that the caller holds: a
// drain keeps them in scalar locals, which the compiler keeps in registers (held in a struct
// that the drain's lambdas captured, they were stored at every pop: +1 % instructions in the
// serial drain). RowFifo is a RowRing over a buffer of its own with its head and count.
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "core/types.h"

namespace sortflow::nscd {

struct RowRing {
  Index* buf;
  std::size_t cap;

  /// The buffer slot k places behind `head` (k <= count).
  static std::size_t slot(std::size_t head, std::size_t k, std::size_t cap) {
    std::size_t i = head + k;
    if (i >= cap) i -= cap;
    return i;
  }
  void push(std::size_t head, std::size_t& count, Index r) const {
    buf[slot(head, count, cap)] = r;
    ++count;
  }
  /// push(r) unless queued[r], and mark r queued, without a branch on it (in a fluidised bed
  /// it is not predictable: the neighbour loops were ~1/5 of the drain): the tail slot is
  /// always written and taken only when r was not queued, so the ring needs one slot more
  /// than the rows it can hold.
  [[gnu::always_inline]] void push_unqueued(std::size_t head, std::size_t& count, Index r,
                                            char* queued) const {
    buf[slot(head, count, cap)] = r;
    count += !queued[r];
    queued[r] = 1;
  }
  Index pop(std::size_t& head, std::size_t& count) const {
    const Index r = buf[head];
    head = head + 1 == cap ? 0 : head + 1;
    --count;
    return r;
  }
  /// The row k places behind `head` (k < count).
  Index peek(std::size_t head, std::size_t k) const { return buf[slot(head, k, cap)]; }
};

struct RowFifo {
  std::vector<Index> buf;
  std::size_t head = 0, count = 0;
  void reset(std::size_t n) {
    buf.resize(std::max<std::size_t>(n, 1));
    head = count = 0;
  }
  /// This FIFO's buffer as a RowRing (with head and count, the FIFO).
  RowRing ring() { return RowRing{buf.data(), buf.size()}; }
  void push(Index r) { ring().push(head, count, r); }
  Index pop() { return ring().pop(head, count); }
  /// The row k places behind the head (k < count).
  Index peek(std::size_t k) const { return buf[RowRing::slot(head, k, buf.size())]; }
  bool empty() const { return count == 0; }
};

}  // namespace sortflow::nscd
