#include <cstddef>
#include <cstdint>
#include <iterator>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#include "mmp/search.hpp"
#include "mmp/search_pools.hpp"

namespace mmp {

namespace {

// The pool cache: most recent pools last. Never destroyed, so a Searcher that
// outlives static destruction (one held by Python at exit) can still return
// its pools; what it holds at exit stays reachable.
class PoolCache {
 public:
  static PoolCache& instance() {
    static PoolCache* cache = new PoolCache;
    return *cache;
  }

  using Pools = std::unique_ptr<SearchPools>;

  // The most recent pools made for this shape, or none.
  Pools take(std::size_t cells, std::int32_t stride) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = kept_.rbegin(); it != kept_.rend(); ++it) {
      if ((*it)->cells == cells && (*it)->stride == stride) {
        Pools pools = std::move(*it);
        kept_.erase(std::next(it).base());
        held_ -= pools->bytes();
        return pools;
      }
    }
    return nullptr;
  }

  void give(Pools pools) {
    if (!pools) return;
    std::vector<Pools> dropped;  // freed outside the lock
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (pools->bytes() > limit_) {
        dropped.push_back(std::move(pools));
      } else {
        held_ += pools->bytes();
        kept_.push_back(std::move(pools));
        evict_to(dropped);
      }
    }
  }

  std::size_t set_limit(std::size_t bytes) {
    std::vector<Pools> dropped;
    std::lock_guard<std::mutex> lock(mutex_);
    const std::size_t old = limit_;
    limit_ = bytes;
    evict_to(dropped);
    return old;
  }

  std::size_t held() {
    std::lock_guard<std::mutex> lock(mutex_);
    return held_;
  }

 private:
  // Drops the oldest pools until the rest fit the limit.
  void evict_to(std::vector<Pools>& dropped) {
    std::size_t oldest = 0;
    while (held_ > limit_) {
      held_ -= kept_[oldest]->bytes();
      dropped.push_back(std::move(kept_[oldest++]));
    }
    kept_.erase(kept_.begin(), kept_.begin() + static_cast<std::ptrdiff_t>(oldest));
  }

  std::mutex mutex_;
  std::vector<Pools> kept_;
  std::size_t held_ = 0;
  std::size_t limit_ = kDefaultPoolCacheBytes;
};

}  // namespace

std::size_t set_pool_cache_limit(std::size_t bytes) { return PoolCache::instance().set_limit(bytes); }
std::size_t pool_cache_bytes() { return PoolCache::instance().held(); }

std::unique_ptr<SearchPools> take_pools(std::size_t cells, std::int32_t stride) {
  return PoolCache::instance().take(cells, stride);
}
void give_pools(std::unique_ptr<SearchPools> pools) { PoolCache::instance().give(std::move(pools)); }

}  // namespace mmp
