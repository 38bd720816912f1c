/* Little-endian fields written to a byte sink, a sink that keeps a running CRC-32, and the
 * matching float-array reader (internal, below every module): the shared pieces of the binary
 * file formats (the network's model file, the DIN model, sample cache and checkpoint). Scalars
 * are read back with core/endian.h. */
#ifndef SDC__CORE_SINK_FIELDS_H
#define SDC__CORE_SINK_FIELDS_H

#include <stddef.h>
#include <stdint.h>
#include "sdc/io.h"

/* Passes every write on to inner, keeping crc = CRC-32 of the bytes so far (start it at 0). */
typedef struct sdc__crc_sink {
    sdc_sink *inner;
    uint32_t crc;
} sdc__crc_sink;
sdc_status sdc__crc_sink_write(void *ctx, const void *data, size_t n);

sdc_status sdc__sink_put_u32(sdc_sink *s, uint32_t v);
sdc_status sdc__sink_put_u64(sdc_sink *s, uint64_t v);
sdc_status sdc__sink_put_f64(sdc_sink *s, double v);
/* n floats as their IEEE-754 bits, little-endian, in 4 KiB writes. */
sdc_status sdc__sink_put_floats(sdc_sink *s, const float *x, size_t n);

/* The double whose little-endian IEEE-754 bits are at p. */
double sdc__le_f64(const unsigned char *p);
/* 1 if all n little-endian floats at p are finite, stored into x (which may be NULL, to check
 * only); 0 at the first that is not (x then holds the ones before it). */
int sdc__get_floats(float *x, const unsigned char *p, size_t n);

#endif
