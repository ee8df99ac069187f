#include "rng.hpp"

#include <array>

namespace snvc::synth {

namespace {

struct Lattice {
  std::array<float, 256 * 256> v{};
  Lattice() {
    Rng r(0x5EEDu);
    for (auto& x : v) x = static_cast<float>(r.uniform());
  }
};

const Lattice& lattice() {
  static const Lattice l;
  return l;
}

}  // namespace

const float* noise_lattice() { return lattice().v.data(); }

}  // namespace snvc::synth
