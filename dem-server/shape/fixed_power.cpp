#include "shape/fixed_power.hpp"

#include <array>
#include <memory>

namespace bedsim::dem {

UnitPower::UnitPower(double e) : e_(e) {
  // binom(e, k) = e (e - 1) ... (e - k + 1) / k!, in long double.
  long double c = 1.0L;
  for (int k = 1; k <= 8; ++k) {
    c *= (static_cast<long double>(e) - (k - 1)) / k;
    series_[k - 1] = static_cast<double>(c);
  }
  for (int j = 0; j < kIntervals; ++j) {
    Node& node = nodes_[j];
    node.centre = (j + 0.5) / kIntervals;  // exact
    node.inverse = static_cast<double>(1.0L / (1.0L + node.centre));
    node.value = static_cast<double>(powl(1.0L + node.centre, static_cast<long double>(e)));
  }
}

FixedRoots::FixedRoots(int n) : n_(n), inv_n_(1.0 / n), up_(1.0 / n), down_(-1.0 / n) {
  for (int b = 0; b < n; ++b) {
    fraction_[b] = static_cast<double>(powl(2.0L, static_cast<long double>(b) / n));
  }
}

struct FixedRootsTable {
  std::array<FixedRoots, FixedRoots::kMaxN + 1> roots;
  FixedRootsTable() {
    for (int n = 2; n <= FixedRoots::kMaxN; ++n) roots[static_cast<std::size_t>(n)] = FixedRoots(n);
  }
};

const FixedRoots* FixedRoots::of(int n) {
  if (n < 2 || n > kMaxN) return nullptr;
  static const std::unique_ptr<FixedRootsTable> table = std::make_unique<FixedRootsTable>();
  return &table->roots[static_cast<std::size_t>(n)];
}

}  // namespace bedsim::dem
