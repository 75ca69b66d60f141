"""isoparam: flattened, parameterized isosurfaces of 3-D volumes, numpy in, numpy out.

Nielson, Lee & Zhang, "Lifting curve parameterization methods to isosurfaces" (CAGD 2004):
face-consistent marching cubes, the 4*-network of lattice-plane curves and system (6).

    import isoparam
    f = isoparam.read_field("scan.nrrd")                                  # any supported format
    v = isoparam.Volume(a, spacing=(sx, sy, sz), origin=(ox, oy, oz))     # a[z, y, x], C order
    r = isoparam.flatten(f, iso=0.5, crop="0:128,0:128,37:62", alpha=0.5, boundary="disk")
    r.positions, r.triangles, r.uv, r.tags   # (V,3) float64, (T,3) uint32, (V,2) float64, (V,4) int32
    r.report                                 # dict: the CLI's JSON report

Long calls release the GIL, take progress=callable(stage, fraction) -> bool (False stops:
Cancelled) and stop on Ctrl-C (KeyboardInterrupt). Arrays returned share the library's
buffers (read-only; .copy() to modify). See docs/python.md.
"""

import os as _os

from . import _core
from ._core import (
    AlphaEvaluationFailed,
    AlphaSearchResult,
    Cancelled,
    Chart,
    DisksResult,
    Error,
    Field,
    FlattenResult,
    Grid,
    InvalidInput,
    IoError,
    ResourceError,
    Surface,
    TopologyError,
    Volume,
    synthetic,
)

__version__ = _core.__version__
#: False when isoparam was built without pictures (ISOPARAM_BUILD_VIZ=OFF): then the picture
#: functions (write_domain_picture, write_checkerboard, write_domain_checkerboard,
#: write_quality_histograms, AlphaSearchResult.write_plot) raise NotImplementedError.
pictures_built = _core.pictures_built

_FLAT = _core._flatten_defaults()
_DISKS = _core._disks_defaults()
_PARAM = _core._param_defaults()

__all__ = [
    "AlphaEvaluationFailed", "AlphaSearchResult", "Cancelled", "Chart", "DisksResult", "Error",
    "Field", "FlattenResult", "Grid", "InvalidInput", "IoError", "ResourceError", "Surface",
    "TopologyError",
    "Volume", "alpha_search", "extract", "flatten", "flatten_disks", "quality", "read_field",
    "read_raw", "read_vdb", "resample", "synthetic", "write_checkerboard",
    "write_domain_checkerboard", "write_domain_picture", "write_nrrd", "write_quality_histograms",
    "write_vdb",
]
# The classes are isoparam.X in reprs, help() and pickled names.
for _cls in (AlphaSearchResult, Chart, DisksResult, Field, FlattenResult, Grid, Surface, Volume):
    _cls.__module__ = "isoparam"
del _cls


def read_field(path):
    """Reads a volume by extension: .nrrd/.nhdr, .nii/.nii.gz (a Volume, whose .array shares
    the voxels) or .vdb (a sparse Field). Raises IoError when the file cannot be read,
    InvalidInput for bad content (with the file name and what is wrong)."""
    return _core.read_field(_os.fspath(path))


def read_raw(path, dims, dtype, *, big_endian=False, spacing=(1.0, 1.0, 1.0),
             origin=(0.0, 0.0, 0.0), header_bytes=0):
    """Reads raw voxels: dims (nx, ny, nz), x fastest in the file, dtype 'uint8', 'int16',
    'uint16' or 'float32'; the file must hold exactly header_bytes + voxels."""
    return _core.read_raw(_os.fspath(path), dims, dtype, big_endian=big_endian, spacing=spacing,
                          origin=origin, header_bytes=header_bytes)


def read_vdb(path, grid=""):
    """Reads an OpenVDB FloatGrid (the first, or the one named) as a sparse Field."""
    return _core.read_vdb(_os.fspath(path), grid)


def write_nrrd(field, path, *, gzip=True, detached=False):
    """Writes a NRRD that reads back to the same lattice and values (native voxel type;
    procedural and sparse fields as float32); a failed write leaves no partial file."""
    _core.write_nrrd(field, _os.fspath(path), gzip=gzip, detached=detached)


def write_vdb(field, path, *, background, grid="density"):
    """Writes an OpenVDB FloatGrid of the field; points whose value equals background stay
    inactive (a sparse grid); written to a temporary file and renamed."""
    _core.write_vdb(field, _os.fspath(path), background=background, grid=grid)


def extract(field, iso, *, crop=None, edge_clamp=_PARAM["edge_clamp"], brick=_PARAM["brick"],
            progress=None):
    """Marching cubes: the isosurface F = iso (separating F > iso from F <= iso) as a Surface.

    crop: None, "x0:x1,y0:y1,z0:z1" or ((x0, x1), (y0, y1), (z0, z1)), half-open lattice
    indices (world coordinates are kept). progress(stage, fraction) -> bool: False stops
    (Cancelled). Raises InvalidInput for a lattice under 2 points per axis or a bad iso.
    """
    return _core._extract(field, iso, {"crop": crop, "edge_clamp": edge_clamp, "brick": brick},
                          progress)


def flatten(field, *, iso=_FLAT["iso"], crop=None, component=None,
            edge_clamp=_FLAT["edge_clamp"], brick=_FLAT["brick"],
            alpha=_FLAT["alpha"], boundary=_FLAT["boundary"], solver=_FLAT["solver"],
            tolerance=_FLAT["tolerance"], max_iterations=_FLAT["max_iterations"],
            max_seconds=_FLAT["max_seconds"], square_corners=None,
            residual_every=_FLAT["residual_every"],
            multigrid_smoother=_FLAT["multigrid_smoother"],
            multigrid_cycle=_FLAT["multigrid_cycle"],
            multigrid_fine_pre_sweeps=_FLAT["multigrid_fine_pre_sweeps"],
            multigrid_krylov=_FLAT["multigrid_krylov"],
            degenerate_relative_area=_FLAT["degenerate_relative_area"],
            histogram_bins=_FLAT["histogram_bins"],
            angle_histogram_lo=_FLAT["angle_histogram_lo"],
            angle_histogram_hi=_FLAT["angle_histogram_hi"],
            area_histogram_lo=_FLAT["area_histogram_lo"],
            area_histogram_hi=_FLAT["area_histogram_hi"],
            max_bytes=_FLAT["max_bytes"], progress=None):
    """Flattens a disk-shaped isosurface: the library's flatten(volume, FlattenOptions).

    Every FlattenOptions field is a keyword with the library's default: iso, crop (None,
    "x0:x1,y0:y1,z0:z1" or ((x0, x1), (y0, y1), (z0, z1))), component (index, largest first;
    None: the surface must be one component), marching cubes edge_clamp and brick, the
    parameterization (alpha, boundary 'disk' | 'square', solver 'auto' | 'direct' |
    'multigrid' | 'sweep' | 'cgnr' | 'lsq5', tolerance, max_iterations, max_seconds,
    square_corners (4 indices into the boundary loop), residual_every, multigrid_smoother
    'line-sweep' | 'gauss-seidel', multigrid_cycle 'v' | 'w' | 'k',
    multigrid_fine_pre_sweeps, multigrid_krylov 'bicgstab' | 'gcr'), the quality options and max_bytes (the memory budget of the
    call, 0: none). Returns a FlattenResult. Raises InvalidInput (bad options, empty
    surface), TopologyError (not a disk: the message says what was found), ResourceError (a
    stage would exceed max_bytes: refused before it allocates; the message gives the
    estimate and the budget), Cancelled (progress returned False), KeyboardInterrupt. A solve that does not converge is not an
    error: see r.converged and r.report["solve"]["status"].
    """
    opts = dict(locals())
    del opts["field"], opts["progress"]
    return _core._flatten(field, opts, progress)


def flatten_disks(field, iso, *, crop=None, components=_DISKS["components"], cuts=(),
                  close_tunnels=_DISKS["close_tunnels"], close_radius=_DISKS["close_radius"],
                  close_budget=_DISKS["close_budget"], close_handles=_DISKS["close_handles"],
                  handles_radius=_DISKS["handles_radius"],
                  handles_budget=_DISKS["handles_budget"],
                  handles_max_set=_DISKS["handles_max_set"], smooth=_DISKS["smooth"],
                  smooth_energy=_DISKS["smooth_energy"],
                  smooth_iterations=_DISKS["smooth_iterations"], min_piece=_DISKS["min_piece"],
                  auto_cut=_DISKS["auto_cut"], cut_handles=_DISKS["cut_handles"],
                  exact_if_flipped=_DISKS["exact_if_flipped"], pack_gap=_DISKS["pack_gap"],
                  equal_density=_DISKS["equal_density"],
                  edge_clamp=_DISKS["edge_clamp"], brick=_DISKS["brick"],
                  alpha=_DISKS["alpha"], boundary=_DISKS["boundary"], solver=_DISKS["solver"],
                  tolerance=_DISKS["tolerance"], max_iterations=_DISKS["max_iterations"],
                  max_seconds=_DISKS["max_seconds"], square_corners=None,
                  residual_every=_DISKS["residual_every"],
                  multigrid_smoother=_DISKS["multigrid_smoother"],
                  multigrid_cycle=_DISKS["multigrid_cycle"],
                  multigrid_fine_pre_sweeps=_DISKS["multigrid_fine_pre_sweeps"],
                  multigrid_krylov=_DISKS["multigrid_krylov"],
                  degenerate_relative_area=_DISKS["degenerate_relative_area"],
                  histogram_bins=_DISKS["histogram_bins"],
                  angle_histogram_lo=_DISKS["angle_histogram_lo"],
                  angle_histogram_hi=_DISKS["angle_histogram_hi"],
                  area_histogram_lo=_DISKS["area_histogram_lo"],
                  area_histogram_hi=_DISKS["area_histogram_hi"],
                  max_bytes=_DISKS["max_bytes"], progress=None):
    """Any isosurface to parameterized disks packed into the unit square (the multi-chart
    chain, `isoparam flatten --disks auto`).

    components: 'largest', 'all', 'K' (index), 'rank:K', 'seed:I,J,K'; cuts: plane cuts
    applied in order ('x=90', 'n=A,B,C:D'); close_tunnels / close_radius / close_budget;
    close_handles / handles_radius / handles_budget / handles_max_set (close small handles
    of a grey-value level set before extraction);
    smooth / smooth_energy / smooth_iterations (shroud smoothing for masks); min_piece;
    auto_cut (cut closed spheres in two); cut_handles (cut graphs); exact_if_flipped;
    pack_gap, equal_density; max_bytes (the chain's memory budget, 0: none); and the
    parameterization and quality keywords of flatten(). Returns a DisksResult. Raises
    InvalidInput, TopologyError, ResourceError, Cancelled, KeyboardInterrupt.
    """
    opts = dict(locals())
    del opts["field"], opts["iso"], opts["progress"]
    return _core._flatten_disks(field, float(iso), opts, progress)


def quality(result_or_positions, triangles=None, uv=None, *,
            degenerate_relative_area=_PARAM["degenerate_relative_area"],
            histogram_bins=_PARAM["histogram_bins"],
            angle_histogram_lo=_PARAM["angle_histogram_lo"],
            angle_histogram_hi=_PARAM["angle_histogram_hi"],
            area_histogram_lo=_PARAM["area_histogram_lo"],
            area_histogram_hi=_PARAM["area_histogram_hi"]):
    """Quality of the map mesh -> uv (flipped, degenerate, angle and area distortion,
    stretch) as a dict with the keys of the report's "quality", plus the index arrays
    flipped_triangles and degenerate_triangles. Takes a FlattenResult, Chart, DisksResult, or
    positions (V, 3) float64, triangles (T, 3) int and uv (V, 2) float64 (C-contiguous).
    """
    opts = {k: v for k, v in locals().items() if k not in ("result_or_positions", "triangles", "uv")}
    return _core._quality(result_or_positions, triangles, uv, opts)


def resample(result_or_positions, triangles=None, uv=None, *, rows=100, cols=100,
             domain="bounds", box=None, inside_tolerance=1e-9, buckets_per_triangle=1.0,
             distance=True, samples=2):
    """The inverse map on a rows x cols grid of the parameter domain (a Grid): positions
    (rows, cols, 3) with NaN outside, inside, quads, and report (the keys of `isoparam
    resample --report`, with the Hausdorff and RMS distances of the grid mesh to the surface
    unless distance=False). domain: 'bounds', 'square', 'disk', or box=(u0, v0, u1, v1).
    """
    opts = {"rows": rows, "cols": cols, "domain": domain, "box": box,
            "inside_tolerance": inside_tolerance, "buckets_per_triangle": buckets_per_triangle}
    return _core._resample(result_or_positions, triangles, uv, opts, distance, samples)


def alpha_search(surface, *, criterion="hausdorff", lo=-0.5, hi=2.5, alpha_tolerance=1e-3,
                 scan_points=7, max_evaluations=100, rows=100, cols=100, samples=2,
                 relative=False, require_converged=True,
                 boundary=_PARAM["boundary"], solver=_PARAM["solver"],
                 tolerance=_PARAM["tolerance"], max_iterations=_PARAM["max_iterations"],
                 max_seconds=_PARAM["max_seconds"], progress=None):
    """Searches [lo, hi] for the alpha that minimizes a criterion of the parameterization
    of a disk (a Surface, FlattenResult or Chart): 'hausdorff' or 'rms' (of the resampled
    rows x cols grid against the surface), 'stretch', 'angle', 'area'. Returns an
    AlphaSearchResult (best_alpha, alphas, objectives, report, write_plot).
    """
    opts = dict(locals())
    del opts["surface"], opts["progress"]
    return _core._alpha_search(surface, opts, progress)


def write_domain_picture(result_or_positions, path, triangles=None, uv=None, *, size=1024,
                         triangulation=True, lines=True):
    """The parameter domain with the 4*-network lines and flipped triangles in red (like the
    paper's Fig. 6), .svg or .png by extension; for a DisksResult, the packed charts."""
    _core._write_domain_picture(result_or_positions, triangles, uv, str(path), size,
                                triangulation, lines)


def write_checkerboard(result_or_positions, path, triangles=None, uv=None, *, checks=8,
                       width=800, height=800, projection="orthographic", view=None):
    """The 3-D surface textured with a checkerboard from its uv, as PNG (view: the direction
    the camera looks along, (x, y, z))."""
    _core._write_checkerboard(result_or_positions, triangles, uv, str(path), checks, width,
                              height, projection, view)


def write_domain_checkerboard(result_or_positions, path, triangles=None, uv=None, *, checks=8,
                              size=800):
    """The parameter domain filled with the same checkerboard, shaded by the 3-D normal (PNG)."""
    _core._write_domain_checkerboard(result_or_positions, triangles, uv, str(path), checks, size)


def write_quality_histograms(result_or_positions, prefix, triangles=None, uv=None, *, png=False):
    """The angle- and area-distortion histograms as PREFIX_angle.svg / PREFIX_area.svg (or
    .png); returns the paths."""
    return _core._write_quality_histograms(result_or_positions, triangles, uv, str(prefix), png)
