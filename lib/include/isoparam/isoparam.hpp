#pragma once
// Everything of the library in one include, for one-line use. Each stage's header can also be
// included on its own; they are listed here in the order the data flows. It sits above every
// stage (lib/include): the pictures, the top stage, are in it when they are built.
#include "isoparam/alpha_search.hpp"
#include "isoparam/charts.hpp"
#include "isoparam/config.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/distance.hpp"
#include "isoparam/error.hpp"
#include "isoparam/flatten.hpp"
#include "isoparam/format.hpp"
#include "isoparam/lattice.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/mesh.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/network.hpp"
#include "isoparam/parameterize.hpp"
#include "isoparam/quality.hpp"
#include "isoparam/resample.hpp"
#include "isoparam/self_intersections.hpp"
#include "isoparam/shroud.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/surface_ops.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/system.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/vec.hpp"
#include "isoparam/volume.hpp"
#include "isoparam/volume_io.hpp"

#if ISOPARAM_WITH_VIZ
#include "isoparam/pictures.hpp"
#include "isoparam/plot.hpp"
#include "isoparam/render.hpp"
#include "isoparam/render3d.hpp"
#endif
