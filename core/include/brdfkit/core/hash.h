// hash.h — the project's few hash functions, once: SplitMix64's finaliser for seeding random
// streams, a hash-combine built on it for keys of several parts, and FNV-1a 64 for content
// hashes of files and settings. None of them is cryptographic; all are fixed forever, because
// seeds, simulated measurements and content hashes written into files are derived from them.
#pragma once
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

namespace brdfkit {

// 2^64 / φ, the golden-ratio increment of SplitMix64 (Steele, Lea, Flood 2014).
inline constexpr uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ull;

// SplitMix64's finaliser (Steele et al. 2014) after adding kGoldenGamma: a bijective 64-bit
// mix, so distinct inputs give distinct, well-spread outputs.
constexpr uint64_t splitmix64(uint64_t z) {
    z += kGoldenGamma;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

// Folds `value` into `seed` (the Boost hash_combine step, then one SplitMix64 multiply and
// shift): order-dependent, for keys made of several integers.
constexpr uint64_t hash_combine(uint64_t seed, uint64_t value) {
    seed ^= value + kGoldenGamma + (seed << 6) + (seed >> 2);
    seed *= 0xbf58476d1ce4e5b9ull;
    return seed ^ (seed >> 31);
}

// FNV-1a 64 (Fowler, Noll, Vo), streamed: feed bytes, read the value or its 16 hex digits.
class Fnv1a64 {
  public:
    void add(std::string_view bytes) {
        for (unsigned char c : bytes) add_byte(c);
    }
    // The 8 bytes of `v`, least significant first (independent of the host's byte order).
    void add_le(int64_t v) {
        for (int i = 0; i < 8; ++i) add_byte(uint8_t(uint64_t(v) >> (8 * i)));
    }
    uint64_t value() const { return h_; }
    std::string hex() const {
        char buf[17];
        std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h_));
        return buf;
    }

  private:
    void add_byte(uint8_t c) {
        h_ ^= c;
        h_ *= 0x100000001b3ull;  // the 64-bit FNV prime
    }
    uint64_t h_ = 0xcbf29ce484222325ull;  // the 64-bit FNV offset basis
};

}  // namespace brdfkit
