#!/usr/bin/python3
"""A field snapshot as a picture like the paper's Figs. 7 and 10.

Reads RUN/fields_solid.h5 and RUN/fields_fluid.h5 (written with `output { fields_every: N }`) at
the snapshot nearest each --step and draws, in an oblique view (orthographic projection):

  - the shell's surface nodes (fewer than 18 springs: the outer and inner surface) coloured by
    the equivalent strain u_eq = sqrt(2/3 u_ij u_ij) (Sec. III B; field `u_eq`), with the half
    z > z_c cut away, where z_c is the shell's centre of mass; the cut face (all nodes with
    z_c - 1.5 < z <= z_c) shows the strain through the thickness;
  - the fluid velocity in the lattice plane nearest z = z_c as red arrows of length
    --arrow-scale x |v| (the paper: "scaled by a factor of 200"), every --every-th node;
  - the wall of the scene (if any) as a grey plane x = position.

The colour scale is shared by all panels (0 .. the largest u_eq of the snapshots, or --vmax).
The largest u_eq of every snapshot (all nodes, not only the drawn ones) is printed as
"max u_eq = V (step S)", V to 9 digits (float32 round trip).

  scripts/render_snapshot.py runs/impact --step 200 600 1000 --arrow-scale 200 1500 200 --out fig7.png
  scripts/lbmlsm render runs/impact --step 600 --out f.png          (the same, through the launcher)

Cost at the paper's scale (314 712 LSM nodes, 118^3 fluid nodes): it reads one fluid plane, not
the whole lattice, and draws the ~28 000 surface nodes that face the viewer: 1.7 s of CPU.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_fields  # noqa: E402  (the shared snapshot readers)

_REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FULL_COORDINATION = 18  # the {100} + {110} springs of an interior node (Sec. II B)


def spring_offsets():
    """The 18 lattice offsets of the {100} and {110} springs."""
    r = (-1, 0, 1)
    return np.array([(i, j, k) for i in r for j in r for k in r if 1 <= i * i + j * j + k * k <= 2])


def coordination(reference):
    """Springs per node, from the reference positions X [N, 3] (simple-cubic sites, Δx = 1):
    the number of the 18 {100}/{110} neighbour sites that hold a node."""
    sites = np.rint(reference - reference[0]).astype(np.int64)
    sites -= sites.min(axis=0) - 1  # every neighbour of a site is then >= 0
    extent = sites.max(axis=0) + 2
    key = lambda s: (s[:, 0] * extent[1] + s[:, 1]) * extent[2] + s[:, 2]  # noqa: E731
    keys = np.sort(key(sites))
    count = np.zeros(len(sites), dtype=np.int64)
    for offset in spring_offsets():
        k = key(sites + offset)
        at = np.minimum(np.searchsorted(keys, k), len(keys) - 1)
        count += keys[at] == k
    return count


def view_basis(elevation, azimuth):
    """Unit vectors (towards the viewer, screen right, screen up) of an orthographic view from
    elevation/azimuth in degrees (matplotlib's convention: azimuth about z from +x)."""
    el, az = np.radians(elevation), np.radians(azimuth)
    towards = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    right = np.array([-np.sin(az), np.cos(az), 0.0])
    up = np.cross(towards, right)
    return towards, right, up


def scene_wall(run):
    """The scene's wall position r_x,w (x = position), or None: from the merged scene that the
    coupler stores in RUN/observables.h5 (parsed with the generated protobuf modules)."""
    import h5py
    path = os.path.join(run, "observables.h5")
    if not os.path.exists(path):
        return None
    with h5py.File(path, "r") as f:
        text = f.attrs.get("scene")
    if text is None:
        return None
    text = text.decode() if isinstance(text, bytes) else str(text)
    try:
        sys.path.insert(0, os.path.join(_REPO, "clients", "python"))
        from lbmlsm_client.scene import parse_scene
        scene = parse_scene(text, path + ":scene")
    except Exception as e:  # no build (generated modules), or a newer schema: no wall drawn
        print(f"render: wall not drawn (cannot parse the scene of {path}: {e})", file=sys.stderr)
        return None
    return scene.wall.position if scene.HasField("wall") else None


class Panel:
    """One snapshot prepared for drawing: the visible shell nodes and the fluid arrows."""

    def __init__(self, run, step, every, arrow_scale, cut, view, fluid=True):
        solid = plot_fields.read_solid(run, step)
        if solid["u_eq"] is None:
            raise SystemExit(f"{run}/fields_solid.h5 ({solid['group']}) has no u_eq "
                             "(written by a solid_solver older than the equivalent strain)")
        self.step, self.group = solid["step"], solid["group"]
        points = solid["points"].astype(np.float64)
        u_eq = solid["u_eq"]
        finite = np.isfinite(u_eq)
        self.max_u_eq = float(u_eq[finite].max()) if finite.any() else float("nan")
        self.node_count = len(points)
        centre = points.mean(axis=0)
        self.z_cut = centre[2] if cut is None else cut
        self.centre = centre
        reference = points - solid["displacement"]
        surface = coordination(reference) < FULL_COORDINATION
        towards, right, up = view
        radial = points - centre
        radial /= np.maximum(np.linalg.norm(radial, axis=1), 1e-12)[:, None]
        # Outer or inner surface: reference radius above or below the middle radius (a + b)/2.
        reference_radius = np.linalg.norm(reference - reference.mean(axis=0), axis=1)
        outer = reference_radius > 0.5 * (reference_radius.min() + reference_radius.max())
        normal = np.where(outer[:, None], radial, -radial)  # outward of the shell material
        below = points[:, 2] <= self.z_cut
        # The cut face: the top 1.5 Δx of what remains, at least one full lattice layer for any
        # strain below 1/3, wherever z_c falls between layers.
        face = below & (points[:, 2] > self.z_cut - 1.5)
        normal[face] = (0.0, 0.0, 1.0)
        # Surface nodes of the remaining half that face the viewer (the others are hidden behind
        # the near side anyway: dropping them halves the drawing), plus the cut face.
        keep = (below & surface & (normal @ towards > -0.3)) | face
        p, n = points[keep], normal[keep]
        depth = p @ towards
        order = np.argsort(depth, kind="stable")  # painter's algorithm: far nodes first
        self.screen = np.column_stack([p @ right, p @ up])[order]
        self.u_eq = u_eq[keep][order]
        light = towards + 0.6 * up + 0.3 * right
        light /= np.linalg.norm(light)
        self.shade = (0.55 + 0.45 * np.clip(n[order] @ light, 0.0, 1.0))
        self.arrows = None
        self.fluid_step = None
        plane = plot_fields.read_fluid_plane(run, self.step, self.z_cut) if fluid else None
        if plane is not None:
            if every <= 0:  # about 24 arrows across the shell's diameter
                every = max(1, int(round(np.ptp(points[:, 0]) / 24)))
            self.fluid_step = plane["step"]
            X, Y = np.meshgrid(plane["x"], plane["y"])
            mask = plane["node_type"] == 0
            sub = np.zeros_like(mask)
            sub[::every, ::every] = True
            mask &= sub
            xyz = np.column_stack([X[mask], Y[mask], np.full(mask.sum(), plane["z"])])
            v = plane["velocity"][mask].astype(np.float64)
            self.arrows = (xyz @ right, xyz @ up, arrow_scale * (v @ right),
                           arrow_scale * (v @ up))
            self.max_speed = float(np.linalg.norm(v, axis=1).max()) if len(v) else 0.0
            self.arrow_scale = arrow_scale
        self.bounds = np.vstack([self.screen.min(axis=0), self.screen.max(axis=0)])


def draw(ax, panel, wall, view, cmap, norm, title):
    import matplotlib.colors as mcolors
    towards, right, up = view
    lo, hi = panel.bounds
    if wall is not None:
        lo, hi = draw_wall(ax, panel, wall, view, lo, hi)
    span = hi - lo
    centre = (lo + hi) / 2
    half = 0.54 * max(span[0], span[1])
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_aspect("equal")
    ax.set_axis_off()
    # Marker size: a little over one lattice spacing in points, so the surface looks closed.
    # The limits are square, so with an equal aspect the drawn box is the smaller side.
    box = ax.get_window_extent()
    spacing = min(box.width, box.height) * 72.0 / ax.figure.dpi / (2 * half)
    rgba = cmap(norm(np.where(np.isfinite(panel.u_eq), panel.u_eq, np.nan)))
    rgba[:, :3] *= panel.shade[:, None]
    rgba[~np.isfinite(panel.u_eq)] = mcolors.to_rgba("0.6")
    ax.scatter(panel.screen[:, 0], panel.screen[:, 1], c=rgba, s=(1.2 * spacing) ** 2,
               marker="o", linewidths=0, zorder=2)
    if panel.arrows is not None:
        x, y, u, v = panel.arrows
        ax.quiver(x, y, u, v, color="red", angles="xy", scale_units="xy", scale=1.0,
                  width=0.0025, headwidth=4, headlength=4, headaxislength=3.5, zorder=3)
    ax.set_title(title, fontsize=9)


def draw_wall(ax, panel, wall, view, lo, hi):
    """The plane x = wall as a grey quadrilateral behind the shell (when the viewer is on the
    shell's side, towards·x > 0, the wall is behind everything; otherwise it is drawn in front,
    translucent). Returns the bounds widened to include it."""
    from matplotlib.patches import Polygon
    towards, right, up = view
    size = 0.6 * (panel.bounds[1] - panel.bounds[0]).max()
    yc, zc = panel.centre[1], panel.z_cut
    corners = np.array([[wall, yc + y, zc + z] for y, z in [(-size, -size), (size, -size),
                                                            (size, 0.0), (-size, 0.0)]])
    quad = np.column_stack([corners @ right, corners @ up])
    in_front = towards[0] < 0
    ax.add_patch(Polygon(quad, closed=True, facecolor="0.75", edgecolor="0.4",
                         alpha=0.35 if in_front else 1.0, zorder=4 if in_front else 1))
    return np.minimum(lo, quad.min(axis=0)), np.maximum(hi, quad.max(axis=0))


def add_arguments(p):
    p.add_argument("run", help="run directory with fields_solid.h5 (and fields_fluid.h5)")
    p.add_argument("--step", type=int, nargs="+", default=[0],
                   help="snapshot step(s), nearest written one is used; several give panels side "
                        "by side (default 0)")
    p.add_argument("--out", required=True, help="PNG file to write")
    p.add_argument("--arrow-scale", type=float, nargs="+", default=[200.0],
                   help="arrow length / |v| in Δx per (Δx/Δt), one value or one per step "
                        "(default 200, as the paper's Fig. 7(a))")
    p.add_argument("--every", type=int, default=0,
                   help="draw an arrow at every N-th fluid node in x and y (default: about 24 "
                        "across the shell)")
    p.add_argument("--vmax", type=float, help="top of the colour scale (default: the largest u_eq)")
    p.add_argument("--cut", type=float, help="cut height z_c (default: the shell's centre of mass)")
    p.add_argument("--elevation", type=float, default=35.0, help="view elevation in degrees "
                   "(90 = from +z; default 35)")
    p.add_argument("--azimuth", type=float, default=-70.0, help="view azimuth in degrees about z "
                   "from +x (default -70: the wall at -x on the left)")
    p.add_argument("--wall", type=float, help="draw the wall plane x = WALL (default: the scene's "
                   "wall, read from RUN/observables.h5; none without a wall)")
    p.add_argument("--no-wall", action="store_true", help="do not draw the wall")
    p.add_argument("--no-fluid", action="store_true", help="no fluid arrows")
    p.add_argument("--size", type=float, default=5.0, help="panel size in inches (default 5)")
    p.add_argument("--dpi", type=int, default=150, help="resolution (default 150)")


def render(args):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colors

    scales = args.arrow_scale
    if len(scales) not in (1, len(args.step)):
        raise SystemExit(f"--arrow-scale: {len(scales)} values for {len(args.step)} steps "
                         "(give one, or one per step)")
    scales = scales * len(args.step) if len(scales) == 1 else scales
    view = view_basis(args.elevation, args.azimuth)
    wall = None if args.no_wall else (args.wall if args.wall is not None else scene_wall(args.run))
    panels = []
    for step, scale in zip(args.step, scales):
        panel = Panel(args.run, step, args.every, scale, args.cut, view, fluid=not args.no_fluid)
        panels.append(panel)
        print(f"max u_eq = {panel.max_u_eq:.9g} (step {panel.step}, {panel.node_count} nodes)")
        if panel.fluid_step is not None and panel.fluid_step != panel.step:
            print(f"render: step {panel.step}: the nearest fluid snapshot is step "
                  f"{panel.fluid_step}", file=sys.stderr)
    vmax = args.vmax if args.vmax is not None else max(p.max_u_eq for p in panels)
    if not np.isfinite(vmax) or vmax <= 0:
        vmax = 1e-12  # an unstrained shell: one colour
    norm = colors.Normalize(0.0, vmax)
    cmap = matplotlib.colormaps["jet"]
    fig = plt.figure(figsize=(args.size * len(panels) + 1.0, args.size), dpi=args.dpi)
    for i, panel in enumerate(panels):
        ax = fig.add_axes([0.01 + i * args.size / (args.size * len(panels) + 1.0), 0.02,
                           0.98 * args.size / (args.size * len(panels) + 1.0), 0.9])
        title = f"t = {panel.step}, cut z = {panel.z_cut:.1f}"
        if panel.arrows is not None:
            title += f"\nfluid arrows x{panel.arrow_scale:g} (max |v| = {panel.max_speed:.2e})"
        draw(ax, panel, wall, view, cmap, norm, title)
    width = args.size * len(panels) + 1.0
    cax = fig.add_axes([(args.size * len(panels) + 0.05) / width, 0.1, 0.15 / width, 0.75])
    bar = fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), cax=cax)
    bar.set_label("equivalent strain $u_{eq}$")
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out, dpi=args.dpi)
    plt.close(fig)
    print(f"wrote {args.out}")
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    return render(p.parse_args())


if __name__ == "__main__":
    sys.exit(main())
