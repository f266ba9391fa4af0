// rng.h — the renderer's random numbers: PCG32 (O'Neill 2014, "PCG: A Family of Simple Fast
// Space-Efficient Statistically Good Algorithms for Random Number Generation") seeded per pixel
// and per sample by a SplitMix64 hash, so every camera sample has its own stream and an image
// depends only on the seed and the sample count — never on the thread count or tile order;
// and PathSampler, which gives a path's first dimensions from an Owen-scrambled Sobol'
// sequence (stratified across the samples of a pixel) with the same determinism.
#pragma once
#include <brdfkit/core/hash.h>

#include <cstdint>

namespace brdfkit {

class Pcg32 {
  public:
    // Stream for (seed, pixel, sample): distinct inputs give statistically independent streams.
    static Pcg32 for_sample(uint64_t seed, uint64_t pixel, uint64_t sample) {
        const uint64_t a = splitmix64(seed ^ splitmix64(pixel ^ splitmix64(sample + 0x632be59bd9b4e019ull)));
        return Pcg32(a, splitmix64(a ^ 0xda3e39cb94b95bdbull));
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

// --- Owen-scrambled Sobol' points (Burley 2020, "Practical Hash-based Owen Scrambling", JCGT
// 9(4)) -------------------------------------------------------------------------------------

constexpr uint32_t reverse_bits32(uint32_t x) {
    x = ((x >> 1) & 0x55555555u) | ((x & 0x55555555u) << 1);
    x = ((x >> 2) & 0x33333333u) | ((x & 0x33333333u) << 2);
    x = ((x >> 4) & 0x0f0f0f0fu) | ((x & 0x0f0f0f0fu) << 4);
    x = ((x >> 8) & 0x00ff00ffu) | ((x & 0x00ff00ffu) << 8);
    return (x >> 16) | (x << 16);
}

// A hash in which every output bit depends only on the input bits below it (adds, and
// multiplications by even constants or by an odd one), so applied to bit-reversed values it is
// an Owen scramble: each binary digit of a point is flipped by a function of the digits above
// it. The constants are Vegdahl's improved Laine–Karras hash (2021), which Burley's paper
// recommends over the original.
constexpr uint32_t laine_karras_permutation(uint32_t x, uint32_t seed) {
    x ^= x * 0x3d20adeau;
    x += seed;
    x *= (seed >> 16) | 1u;
    x ^= x * 0x05526c56u;
    x ^= x * 0x53a22864u;
    return x;
}

// Owen scramble of a 32-bit fixed-point fraction (or of a sample index read as one).
constexpr uint32_t nested_uniform_scramble(uint32_t x, uint32_t seed) {
    return reverse_bits32(laine_karras_permutation(reverse_bits32(x), seed));
}

// Dimension 1 of Sobol' (dimension 0 is the bit-reversed index): the generator of Kollig &
// Keller 2002; the two together are a (0, 2)-sequence in base 2 (every aligned block of 2^m
// points is stratified in every 2^a × 2^b grid with a + b = m).
constexpr uint32_t sobol_dimension1(uint32_t index) {
    uint32_t r = 0;
    for (uint32_t v = 1u << 31; index != 0; index >>= 1, v ^= v >> 1)
        if (index & 1u) r ^= v;
    return r;
}

// sobol_dimension1 by bytes (it is linear over GF(2): the XOR of the images of the index's
// bytes), from four 256-entry tables: shuffled indices use all 32 bits, where the bit loop
// would take 32 data-dependent branches.
struct SobolDimension1Tables {
    uint32_t t[4][256] = {};
    constexpr SobolDimension1Tables() {
        for (int b = 0; b < 4; ++b)
            for (uint32_t i = 0; i < 256; ++i) t[b][i] = sobol_dimension1(i << (8 * b));
    }
};
inline constexpr SobolDimension1Tables kSobolDimension1{};
constexpr uint32_t sobol_dimension1_fast(uint32_t i) {
    return kSobolDimension1.t[0][i & 255u] ^ kSobolDimension1.t[1][(i >> 8) & 255u] ^
           kSobolDimension1.t[2][(i >> 16) & 255u] ^ kSobolDimension1.t[3][i >> 24];
}

// The random numbers of one camera sample: sample `sample` of pixel `pixel` for `seed`.
//
// Dimensions come in slots, drawn in order: next_2d() and next_1d() each take the next slot.
// A slot is one point of its own randomisation of the Sobol' (0, 2)-sequence — the index
// shuffled and both coordinates Owen-scrambled with hashes of (seed, pixel, slot) — at the
// sample's index, so across the samples of a pixel every slot is stratified (samples 0..2^m−1
// form a (0, m, 2)-net), while within one sample the slots are independent uniforms
// (independent scrambles), and pixels are independent of each other. A path may therefore use
// its slots for whatever it needs in any order, also conditionally: the numbers of a sample are
// always i.i.d. uniform, so every estimator stays unbiased; what is consumed the same way
// by all samples of a pixel (camera jitter, the first bounces' light and BRDF samples) is also
// stratified. The 32 Sobol' bits are completed to 53 by random low bits (Owen scrambling to
// full depth), so tiny probabilities (a sun of 1e-6 of the map) are resolved as with Pcg32.
// Slots beyond kSobolSlots, and uniform(), come from a Pcg32 stream of the same sample
// (stratifying deep bounces gains little and costs hashing).
//
// Everything depends only on (seed, pixel, sample): the determinism contract of integrator.h.
class PathSampler {
  public:
    static constexpr int kSobolSlots = 16;

    // `stratified` false: every number from the PCG32 stream (independent samples, for
    // comparisons and for tests of the plain Monte Carlo convergence rate).
    PathSampler(uint64_t seed, uint64_t pixel, uint64_t sample, bool stratified = true)
        : rng_(Pcg32::for_sample(seed, pixel, sample)),
          pixel_seed_(splitmix64(seed ^ splitmix64(pixel ^ 0x4f1bbcdcbfa53e0bull))),
          index_(uint32_t(sample)),
          reversed_index_(reverse_bits32(index_)),
          slot_(stratified ? 0 : kSobolSlots) {}

    // One uniform in [0, 1) (a stratified slot while slots last): the Owen-scrambled radical
    // inverse of the sample index.
    double next_1d() {
        if (slot_ >= kSobolSlots) return rng_.uniform();
        return complete(reverse_bits32(laine_karras_permutation(index_, uint32_t(slot_hash()))));
    }
    // Two uniforms in [0, 1) of one stratified 2D slot: Burley's shuffled, scrambled Sobol'
    // point — the index Owen-scrambled (a shuffle, so that slots are decorrelated), then each
    // coordinate Owen-scrambled. (Both scrambles are needed: the shuffle alone maps the first
    // 2^m samples to an aligned block of the sequence, whose radical inverses share all digits
    // below the m-th — the same offset in every stratum, which correlates the samples.)
    void next_2d(double& u1, double& u2) {
        if (slot_ >= kSobolSlots) {
            u1 = rng_.uniform();
            u2 = rng_.uniform();
            return;
        }
        const uint64_t h = slot_hash(), h2 = splitmix64(h);
        const uint32_t index = reverse_bits32(laine_karras_permutation(reversed_index_, uint32_t(h)));
        u1 = complete(reverse_bits32(laine_karras_permutation(index, uint32_t(h >> 32))));
        u2 = complete(nested_uniform_scramble(sobol_dimension1_fast(index), uint32_t(h2)));
    }
    // An unstratified uniform in [0, 1) from the sample's PCG32 stream (does not take a slot).
    double uniform() { return rng_.uniform(); }

  private:
    Pcg32 rng_;
    uint64_t pixel_seed_;
    uint32_t index_, reversed_index_;
    int slot_ = 0;

    uint64_t slot_hash() { return splitmix64(pixel_seed_ + kGoldenGamma * uint64_t(++slot_)); }
    // 32 stratified high bits and 21 random low bits: a 53-bit uniform in [0, 1).
    double complete(uint32_t high) { return double((uint64_t(high) << 21) | (rng_.next_u32() >> 11)) * 0x1.0p-53; }
};

}  // namespace brdfkit
