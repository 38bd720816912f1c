/* One Adam step over flat float arrays (internal), torch.optim.Adam's arithmetic:
 *   g = grad + wd p;  m = b1 m + (1 - b1) g;  v = b2 v + (1 - b2) g^2;
 *   p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps),  t = step (1 for the first).
 * The one Adam of the library: the network's optimiser (sdc_nn_adam_step), test-time
 * refinement, the neural field's fit and the DIN decoder's training and code inference. */
#ifndef SDC_CORE_ADAM_H
#define SDC_CORE_ADAM_H

#include <stddef.h>

void sdc__adam_update(float *p, const float *grad, float *m, float *v, size_t n, long long t,
                      float lr, float b1, float b2, float eps, float wd);

#endif
