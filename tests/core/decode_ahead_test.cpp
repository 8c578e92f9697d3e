// DecodeAhead (core/decode_ahead.h): records are read ahead, decoded only when taken (or
// prefetched on request); skipped records are never decoded; counts through the API.
#include "core/decode_ahead.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

namespace serdp {
namespace {

struct Rec {
  double timestamp = 0;
  int id = 0;
};

// A source of `n` records 0.1 s apart; decode fails for the ids in `bad`, records what it decoded.
struct Source {
  explicit Source(int count, std::set<int> undecodable = {}) : n(count), bad(std::move(undecodable)) {}
  int n = 0, next = 0;
  std::set<int> bad;
  std::mutex m;
  std::vector<int> decoded;
  std::optional<Rec> Read() {
    if (next >= n) return std::nullopt;
    const int i = next++;
    return Rec{0.1 * i, i};
  }
  std::optional<int> Decode(const Rec& r) {
    std::lock_guard lock(m);
    decoded.push_back(r.id);
    if (bad.count(r.id)) return std::nullopt;
    return r.id * 10;
  }
  std::set<int> DecodedSet() {
    std::lock_guard lock(m);
    return {decoded.begin(), decoded.end()};
  }
  // Waits (at most 5 s) until `id` was decoded.
  bool WaitDecoded(int id) {
    for (int i = 0; i < 5000; ++i) {
      if (DecodedSet().count(id)) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    return false;
  }
};

using Reader = DecodeAhead<Rec, int>;

Reader Make(Source& s, Reader::Mode mode, int64_t limit = 0, size_t depth = 8) {
  return Reader([&] { return s.Read(); }, [&](const Rec& r) { return s.Decode(r); }, depth, limit, mode);
}

TEST(DecodeAhead, OfflineDecodesEveryRecordInOrder) {
  Source s(20);
  auto r = Make(s, Reader::Mode::kAll, 0, 3);
  for (int i = 0; i < 20; ++i) {
    ASSERT_NE(r.Front(), nullptr);
    EXPECT_EQ(r.Front()->id, i);
    EXPECT_EQ(r.Take(), i * 10);
  }
  EXPECT_EQ(r.Front(), nullptr);
  EXPECT_FALSE(r.Take());
  EXPECT_EQ(r.stats().decoded, 20);
  EXPECT_EQ(r.stats().unused, 0);
}

// The real-time case: the consumer skips records 1-5 and 7-8 and takes 0, 6 and 9. Only the
// taken ones are decoded, whether prefetched (the request names them) or on demand.
TEST(DecodeAhead, SkippedRecordsAreNeverDecoded) {
  Source s(10);
  auto r = Make(s, Reader::Mode::kOnRequest);
  EXPECT_EQ(r.Take(), 0);  // the first record is requested from the start
  r.Prefetch(0.65);        // the consumer expects to want the record at 0.6 s next
  ASSERT_TRUE(s.WaitDecoded(6));
  for (int i = 1; i <= 5; ++i) {
    ASSERT_EQ(r.Front()->id, i);
    r.Skip();
  }
  EXPECT_EQ(r.Take(), 60);
  r.Skip();  // 7, 8: skipped with no request
  r.Skip();
  EXPECT_EQ(r.Take(), 90);  // decoded on demand
  EXPECT_EQ(r.Front(), nullptr);
  EXPECT_EQ(s.DecodedSet(), (std::set<int>{0, 6, 9}));
  const Reader::Stats st = r.stats();
  EXPECT_EQ(st.decoded, 3);
  EXPECT_EQ(st.unused, 0);
  EXPECT_EQ(st.failed, 0);
}

// A request is answered with the newest record at or before its time (here 4 of 0-9 at 0.45 s),
// decoded ahead on the reader thread; a guess that the consumer then skips is counted unused.
TEST(DecodeAhead, PrefetchDecodesTheNewestDueRecordAhead) {
  Source s(10);
  auto r = Make(s, Reader::Mode::kOnRequest);
  EXPECT_EQ(r.Take(), 0);
  r.Prefetch(0.45);
  ASSERT_TRUE(s.WaitDecoded(4));
  EXPECT_GE(r.stats().ahead, 1);  // record 4 (and record 0 when the reader was first)
  EXPECT_EQ(s.DecodedSet(), (std::set<int>{0, 4}));
  for (int i = 1; i <= 4; ++i) r.Skip();  // the guess missed: 4 is skipped too
  EXPECT_EQ(r.Take(), 50);
  EXPECT_EQ(r.stats().unused, 1);
  EXPECT_EQ(r.stats().decoded, 3);
}

// An undecodable record is never handed out; it does not count towards the limit, so a
// consumer stopping at N gets N decodable records (--max-frames), and the source is read no
// further than that.
TEST(DecodeAhead, UndecodableRecordsAreSkippedAndTheLimitCountsTheRest) {
  for (auto mode : {Reader::Mode::kAll, Reader::Mode::kOnRequest}) {
    Source s(10, {1});
    {
      auto r = Make(s, mode, 3);
      EXPECT_EQ(r.Take(), 0);
      std::vector<int> got;
      while (r.Front()) {
        if (auto v = r.Take()) got.push_back(*v);
      }
      EXPECT_EQ(got, (std::vector<int>{20, 30}));
      EXPECT_EQ(r.stats().failed, 1);
    }
    EXPECT_EQ(s.next, 4);  // 0-3: three decodable and the bad one, nothing beyond
  }
}

TEST(DecodeAhead, ErrorsAreRethrown) {
  int n = 0;
  Reader r(
      [&]() -> std::optional<Rec> {
        if (n == 2) throw std::runtime_error("bad file");
        return Rec{0.1 * n, n++};
      },
      [](const Rec& x) -> std::optional<int> {
        if (x.id == 1) throw std::logic_error("decoder broke");
        return x.id;
      },
      4, 0, Reader::Mode::kOnRequest);
  EXPECT_EQ(r.Take(), 0);
  EXPECT_THROW(r.Take(), std::logic_error);
  EXPECT_THROW(r.Front(), std::runtime_error);
}

TEST(DecodeAhead, StopJoinsAReaderOnAFullWindow) {
  std::atomic<int> reads{0};
  Reader r(
      [&]() -> std::optional<Rec> {
        return Rec{0, reads++};
      },
      [](const Rec& x) { return std::optional<int>(x.id); }, 2, 0, Reader::Mode::kOnRequest);
  EXPECT_EQ(r.Take(), 0);
  r.Stop();
  EXPECT_LE(reads.load(), 4);
}

}  // namespace
}  // namespace serdp
