/* Random numbers. Every sample owns a PCG32 stream derived by hashing
 * (seed, pixel, sample index, pass), so a render is the same whatever the
 * thread count or tile order (DESIGN.md section 7). PCG: O'Neill 2014. */
#ifndef PN_MATH_RNG_H
#define PN_MATH_RNG_H

#include <stdint.h>

typedef struct rng { uint64_t state, inc; } rng;

/* 64-bit finaliser of MurmurHash3 / splitmix64: a bijective mixer. */
static inline uint64_t hash_u64(uint64_t x)
{
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ull;
    x ^= x >> 33;
    return x;
}
static inline uint64_t hash_combine(uint64_t h, uint64_t v)
{
    return hash_u64(h ^ (v + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2)));
}

static inline uint32_t rng_next_u32(rng *r)
{
    uint64_t old = r->state;
    r->state = old * 6364136223846793005ull + r->inc;
    uint32_t xorshifted = (uint32_t)(((old >> 18u) ^ old) >> 27u);
    uint32_t rot = (uint32_t)(old >> 59u);
    return (xorshifted >> rot) | (xorshifted << ((-rot) & 31u));
}

/* Stream for (seed, a, b, c): independent streams for distinct keys. */
static inline rng rng_make(uint64_t seed, uint64_t a, uint64_t b, uint64_t c)
{
    rng r;
    uint64_t h = hash_combine(hash_combine(hash_combine(hash_u64(seed + 1), a), b), c);
    r.state = 0;
    r.inc = (hash_u64(h ^ 0xda3e39cb94b95bdbull) << 1u) | 1u;
    rng_next_u32(&r);
    r.state += h;
    rng_next_u32(&r);
    return r;
}

/* Uniform float in [0, 1): 24 random mantissa bits, never returns 1. */
static inline float rng_next_float(rng *r) { return (float)(rng_next_u32(r) >> 8) * 0x1p-24f; }

#endif
