// Counters, declared once where they are counted, as a list of X(field, "stats name", rule): the
// list makes the struct's fields, and the two functions below combine and report every counter
// of it by its rule (after pbrt-v4's STAT_COUNTER and llvmpipe's LP_COUNT). Adding a counter is
// one line in its list. (Comments inside a list are /* */: a // comment would swallow the line
// continuation.)
#pragma once

#include <algorithm>
#include <cstdint>

namespace dsr {

enum class CounterRule : uint8_t {
  Sum,   // summed over tiles, threads and samples
  Max,   // the greatest over tiles, passes and samples
  Last,  // one value per render, not summed: the last one given
  NsAsMs // nanoseconds of thread time, summed, reported as milliseconds (a stats measure)
};

#define DSR_COUNTER_FIELD(field, name, rule) uint64_t field = 0;
#define DSR_COUNTER_ENTRY(field, name, rule) f(name, ::dsr::CounterRule::rule, &CounterSelf::field);
// Inside struct `Self`: its counter fields and Self::for_each_counter(f), which calls
// f(name, rule, member pointer) for each.
#define DSR_COUNTERS(Self, LIST)                                                                                       \
  LIST(DSR_COUNTER_FIELD)                                                                                              \
  template <typename F> static void for_each_counter(F &&f) {                                                          \
    using CounterSelf = Self;                                                                                          \
    LIST(DSR_COUNTER_ENTRY)                                                                                            \
  }

// into = into (+) from, every counter by its rule: what tiles, threads and passes of one stage give.
template <typename Counters> void combine_counters(Counters &into, const Counters &from) {
  Counters::for_each_counter([&](const char *, CounterRule rule, uint64_t Counters::*m) {
    into.*m = rule == CounterRule::Max    ? std::max(into.*m, from.*m)
              : rule == CounterRule::Last ? from.*m
                                          : into.*m + from.*m;
  });
}

} // namespace dsr
