/* Checksums shared by the file formats (model files, training checkpoints, PNG): internal to
 * the library, below every module. */
#ifndef SDC__CORE_CHECKSUM_H
#define SDC__CORE_CHECKSUM_H

#include <stddef.h>
#include <stdint.h>

/* CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320, as zlib's crc32). */
uint32_t sdc__crc32(uint32_t crc, const void *data, size_t n);

#endif
