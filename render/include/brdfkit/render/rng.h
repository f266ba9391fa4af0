// rng.h — the renderer's random numbers: PCG32 (O'Neill 2014, "PCG: A Family of Simple Fast
// Space-Efficient Statistically Good Algorithms for Random Number Generation") seeded per pixel
// and per sample by a SplitMix64 hash, so every camera sample has its own stream and an image
// depends only on the seed and the sample count — never on the thread count or tile order.
#pragma once
#include <cstdint>

namespace brdfkit {

// SplitMix64 finaliser (Steele et al. 2014): a bijective 64-bit mix.
constexpr uint64_t mix64(uint64_t z) {
    z += 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

class Pcg32 {
  public:
    // Stream for (seed, pixel, sample): distinct inputs give statistically independent streams.
    static Pcg32 for_sample(uint64_t seed, uint64_t pixel, uint64_t sample) {
        const uint64_t a = mix64(seed ^ mix64(pixel ^ mix64(sample + 0x632be59bd9b4e019ull)));
        return Pcg32(a, mix64(a ^ 0xda3e39cb94b95bdbull));
    }
    Pcg32(uint64_t init_state, uint64_t init_seq) {
        inc_ = (init_seq << 1u) | 1u;
        next_u32();
        state_ += init_state;
        next_u32();
    }
    uint32_t next_u32() {
        const uint64_t old = state_;
        state_ = old * 6364136223846793005ull + inc_;
        const uint32_t xorshifted = uint32_t(((old >> 18u) ^ old) >> 27u);
        const uint32_t rot = uint32_t(old >> 59u);
        return (xorshifted >> rot) | (xorshifted << ((-rot) & 31u));
    }
    // Uniform in [0, 1) with 53 random bits (two outputs), so tiny probabilities (a sun that
    // is 1e-6 of the map) are resolved.
    double uniform() {
        const uint64_t hi = next_u32(), lo = next_u32();
        return double(((hi << 32) | lo) >> 11) * 0x1.0p-53;
    }

  private:
    uint64_t state_ = 0, inc_ = 1;
};

}  // namespace brdfkit
