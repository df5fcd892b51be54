#pragma once
// A bounded multi-producer queue that holds its elements by value: D. Vyukov's bounded MPMC array
// queue (each cell carries a sequence number saying whose turn it is), used here with one consumer,
// the server thread. A push moves the element into a preallocated cell and a pop moves it out, so
// the hand-off itself allocates nothing — boost::lockfree::queue takes only trivially copyable
// elements, which for an Event meant a heap copy per object and a pointer in the queue.
//
// Neither side ever waits: a full queue refuses the push (the caller counts the drop), and a cell
// whose producer has claimed it but not yet filled it reads as empty until it has; that producer
// then wakes the consumer itself (Server::wake), so nothing is left behind.
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>

namespace gaitd::daemon {

template <class T>
class BoundedQueue {
 public:
  // Rounded up to a power of two.
  explicit BoundedQueue(std::size_t capacity)
      : mask_(std::bit_ceil(capacity < 2 ? std::size_t{2} : capacity) - 1), cells_(new Cell[mask_ + 1]) {
    for (std::size_t i = 0; i <= mask_; ++i) cells_[i].seq.store(i, std::memory_order_relaxed);
  }
  BoundedQueue(const BoundedQueue&) = delete;
  BoundedQueue& operator=(const BoundedQueue&) = delete;

  std::size_t capacity() const { return mask_ + 1; }

  // Any thread. False when full (`value` is left as it was).
  bool push(T&& value) {
    std::size_t pos = head_.load(std::memory_order_relaxed);
    while (true) {
      Cell& cell = cells_[pos & mask_];
      const std::size_t seq = cell.seq.load(std::memory_order_acquire);
      const auto turn = static_cast<std::intptr_t>(seq) - static_cast<std::intptr_t>(pos);
      if (turn == 0) {
        if (head_.compare_exchange_weak(pos, pos + 1, std::memory_order_relaxed)) {
          cell.value = std::move(value);
          cell.seq.store(pos + 1, std::memory_order_release);
          return true;
        }
      } else if (turn < 0) {
        return false;  // the cell a lap ahead is not consumed yet
      } else {
        pos = head_.load(std::memory_order_relaxed);
      }
    }
  }

  // One consumer thread at a time. False when empty.
  bool pop(T& out) {
    const std::size_t pos = tail_.load(std::memory_order_relaxed);
    Cell& cell = cells_[pos & mask_];
    if (cell.seq.load(std::memory_order_acquire) != pos + 1) return false;
    out = std::move(cell.value);
    cell.value = T{};  // nothing the element owned stays alive in the queue
    tail_.store(pos + 1, std::memory_order_relaxed);
    cell.seq.store(pos + mask_ + 1, std::memory_order_release);
    return true;
  }

 private:
  struct Cell {
    std::atomic<std::size_t> seq{0};
    T value{};
  };
  const std::size_t mask_;
  const std::unique_ptr<Cell[]> cells_;
  // Apart from each other and from the cells: producers write head_, the consumer tail_.
  alignas(64) std::atomic<std::size_t> head_{0};  // next cell to fill
  alignas(64) std::atomic<std::size_t> tail_{0};  // next cell to empty (consumer only)
};

}  // namespace gaitd::daemon
