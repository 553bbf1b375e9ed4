// A FIFO of row indices in a ring buffer of fixed capacity (each row is in it at most once, so
// capacity n_rows never overflows): the queue of the region-parallel queue solver and of the
// position correction. (The serial queue solver's drain keeps its ring buffer inline.)
#pragma once

#include <algorithm>
#include <cstddef>
#include <vector>

#include "core/types.h"

namespace sortflow::nscd {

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
};

}  // namespace sortflow::nscd
