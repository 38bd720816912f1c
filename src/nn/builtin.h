/* Internal: the table of model files embedded at build time (tools/embed/bin2c.c writes it
 * into build/<config>/gen/builtin_models.c from the .sdcnn files of models/). */
#ifndef SDC_NN_BUILTIN_H
#define SDC_NN_BUILTIN_H
#include <stddef.h>

typedef struct sdc__builtin_model {
    const char *name;            /* the file's base name without .sdcnn, e.g. "sdc-default" */
    const unsigned char *data;   /* the file's bytes (docs/model-format.md) */
    size_t size;
} sdc__builtin_model;

extern const sdc__builtin_model sdc__builtin_models[];
extern const size_t sdc__builtin_model_count;

#endif
