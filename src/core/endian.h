/* Byte order and float bits, internal and below every module: explicit little/big-endian
 * encoding to and from bytes (no alignment or host-order assumptions) for the file formats
 * (grids, meshes, model files, training checkpoints). */
#ifndef SDC__CORE_ENDIAN_H
#define SDC__CORE_ENDIAN_H

#include <stdint.h>
#include <string.h>

static inline uint32_t sdc__le32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static inline uint64_t sdc__le64(const unsigned char *p)
{
    return (uint64_t)sdc__le32(p) | (uint64_t)sdc__le32(p + 4) << 32;
}
static inline uint32_t sdc__be32(const unsigned char *p)
{
    return (uint32_t)p[3] | (uint32_t)p[2] << 8 | (uint32_t)p[1] << 16 | (uint32_t)p[0] << 24;
}
static inline void sdc__put_le32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++) p[i] = (unsigned char)(v >> (8 * i));
}
static inline void sdc__put_le64(unsigned char *p, uint64_t v)
{
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(v >> (8 * i));
}

/* The float whose IEEE-754 bits are u, and back. */
static inline float sdc__f32_bits(uint32_t u)
{
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}
static inline uint32_t sdc__bits_f32(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

#endif
