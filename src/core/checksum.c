/* CRC-32 (core/checksum.h). */
#include "core/checksum.h"

uint32_t sdc__crc32(uint32_t crc, const void *data, size_t n)
{
    /* Bitwise-table-free CRC-32 would be slow on 1 MB; a 256-entry table built per call is
     * cheap next to the data (kept local: no global state). */
    uint32_t table[256];
    for (uint32_t i = 0; i < 256; i++) {
        uint32_t c = i;
        for (int k = 0; k < 8; k++) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        table[i] = c;
    }
    const unsigned char *p = data;
    crc = ~crc;
    for (size_t i = 0; i < n; i++) crc = table[(crc ^ p[i]) & 0xFF] ^ (crc >> 8);
    return ~crc;
}
