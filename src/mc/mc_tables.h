/* Internal: Marching Cubes 33 tables (generated into mc_tables.c by tools/ref/gen_mc_tables.py).
 *
 * Cell frame: corner c at (x, y, z) = (0,0,0) (1,0,0) (1,1,0) (0,1,0) (0,0,1) (1,0,1) (1,1,1)
 * (0,1,1) for c = 0..7, where x runs along the grid's fastest axis (k), y along j and z along i.
 * The configuration index has bit c set when corner c is strictly above the level. Local vertex
 * ids 0..11 are the cube edges (sdc__mc_edge_corners), 12 the cell's interior vertex. Faces 1..6
 * are corner cycles (A, B, C, D) (y=0, x=1, y=1, x=0, z=0, z=1).
 *
 * Decision procedure for a configuration cfg:
 *   bits = for each k < cfg.nfaces: face test of face |faces[k]| with sign faces[k] (bit k);
 *   st = states[cfg.state0 + bits];
 *   outcome = st.test ? interior test (st.test == 1: planes across z, else the plane through the
 *             crossing on edge st.test - 2), with sign st.s : true;
 *   triangles: tris[st.off[o] .. st.off[o] + st.n[o]) with o = outcome ? 0 : 1.
 * Triangles are counter-clockwise seen from the positive side in the cell frame. */
#ifndef SDC__MC_TABLES_H
#define SDC__MC_TABLES_H

#include <stddef.h>

typedef struct sdc__mc_config {
    signed char ncase;        /* Lewiner's case number 0..14 */
    unsigned char nfaces;     /* ambiguous faces tested */
    signed char faces[6];     /* face number 1..6, negative when the test asks for the
                                 non-positive corners (more than 4 corners positive) */
    unsigned short state0;    /* first of 2^nfaces states */
    unsigned short edges;     /* bit e: cube edge e is crossed */
} sdc__mc_config;

typedef struct sdc__mc_state {
    signed char test;         /* 0 none, 1 interior test across z planes, 2 + e: through edge e */
    signed char s;            /* sign handed to the interior test */
    unsigned char center;     /* bit o: tiling o uses the interior vertex */
    unsigned char impossible; /* face outcomes no trilinear function produces (case 13) */
    unsigned short off[2];    /* tiling for outcome true [0] and false [1] */
    unsigned char n[2];       /* triangle counts */
} sdc__mc_state;

extern const sdc__mc_config sdc__mc_configs[256];
extern const sdc__mc_state sdc__mc_states[];
extern const unsigned char sdc__mc_tris[][3];
extern const unsigned char sdc__mc_edge_corners[12][2];
extern const unsigned char sdc__mc_face_corners[7][4];
/* Per edge e = (a, b): the three parallel edges (start, end) B, C, D of the section square,
 * C the one diagonally opposite e; starts lie on a's side. */
extern const unsigned char sdc__mc_section[12][3][2];
extern const size_t sdc__mc_nstates, sdc__mc_ntris;

#endif
