/* sdc/sdc.h - umbrella header: signed distance grids to triangle meshes. */
#ifndef SDC_SDC_H
#define SDC_SDC_H
#include "sdc/status.h"
#include "sdc/io.h"
#include "sdc/grid.h"
#include "sdc/mesh.h"
#include "sdc/analytic.h"
#include "sdc/mc.h"
#include "sdc/dual.h"
#include "sdc/nn.h"
#include "sdc/geom.h"
#include "sdc/sdf.h"
#include "sdc/field.h"
#include "sdc/din.h"
#include "sdc/metrics.h"
#include "sdc/loss.h"
#include "sdc/sdcmesh.h"
#include "sdc/untangle.h"
#include "sdc/train.h"
#include "sdc/render.h"
#include "sdc/ndc.h"
#endif
