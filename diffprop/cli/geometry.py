"""``diffprop geometry``: derived quantities, the panel mesh, pictures and exports of a propeller.

Reads ``[propeller]`` (and the optional ``[mesh]``, :mod:`diffprop.io.mesh_case`), builds the
mesh (:func:`diffprop.geometry.mesh.build_mesh`, default wake pitch = the blade pitch), checks
it (:func:`check_mesh`), prints the derived quantities (:mod:`diffprop.geometry.derived`) and
the mesh statistics, and writes into ``--out DIR``:

    geometry_3d.png       blades + hub with panels (cf. the paper's Fig. 5)
    geometry_wake.png     blades + hub + wake sheets (Fig. 6)
    geometry_outline.png  expanded and projected blade outline
    geometry_radial.png   radial distributions (table stations and interpolants)
    propeller.stl         watertight triangulated blades + hub (metres)
    panels.vtu            all body and wake panels with area/normal fields (ParaView)
    offsets.csv           section offsets r_R, side, k, x_c, x_m, y_m, z_m (CAD import)
"""

from __future__ import annotations

from diffprop.cli import add_common_arguments, add_mesh_argument, mesh_options_from_args
from diffprop.geometry import mesh as M
from diffprop.geometry import radial
from diffprop.io.case import load_case
from diffprop.io.mesh_case import mesh_label
from diffprop.io.output import atomic_savefig, prepare_output_dir
from diffprop.io.propeller import load_propeller

COMMAND = "geometry"
HELP = "propeller geometry: derived quantities, panel mesh, pictures, STL/VTU/offsets export"
ORDER = 20
FILES = ("geometry_3d.png", "geometry_wake.png", "geometry_outline.png", "geometry_radial.png",
         "propeller.stl", "panels.vtu", "offsets.csv")

_DERIVED_LABELS = [
    ("expanded_area_ratio", "expanded area ratio EAR (hub..tip)", ".4f"),
    ("expanded_area_ratio_table_range", "EAR over the table's range", ".4f"),
    ("developed_area_ratio", "developed area ratio", ".4f"),
    ("projected_area_ratio", "projected area ratio", ".4f"),
    ("mean_pitch_ratio", "mean pitch ratio (chord weighted)", ".4f"),
    ("pitch_ratio_0.7R", "P/D at 0.7 R", ".4f"),
    ("max_chord_ratio", "max chord / D", ".4f"),
    ("max_chord_r_R", "r/R of max chord", ".3f"),
    ("blade_area_m2", "expanded blade area, one blade [m2]", ".6g"),
    ("blade_volume_m3", "blade volume, one blade [m3]", ".6g"),
]


def add_arguments(parser) -> None:
    add_common_arguments(parser)
    add_mesh_argument(parser)


def _derived_lines(propeller) -> list[str]:
    from diffprop.geometry.derived import derived_quantities

    d = derived_quantities(propeller)
    lines = []
    for key, label, spec in _DERIVED_LABELS:
        if key in d:
            lines.append(f"  {label:<40} {format(d[key], spec)}")
    return lines


def _stats_lines(stats: dict, mesh: M.PropellerMesh, opts: M.MeshOptions) -> list[str]:
    return [
        f"  blade panels {2 * opts.chordwise_panels} x {opts.radial_panels} = "
        f"{stats['blade_panels_per_blade']} per blade (NC = {opts.chordwise_panels} per side), "
        f"hub {mesh.hub_nodes.shape[0] - 1} x {mesh.hub_nodes.shape[1] - 1} = "
        f"{stats['hub_panels_per_sector']} per sector, "
        f"wake {mesh.wake_panel_count} x {opts.radial_panels} per blade",
        f"  body panels (all blades + hub) {stats['body_panels']}, wake panels "
        f"{stats['wake_panels']}",
        f"  body area {stats['body_area_m2']:.6g} m2, enclosed volume "
        f"{stats['enclosed_volume_m3']:.6g} m3, |sum n dS| / area = {stats['closure']:.2e}",
        f"  smallest panel {stats['min_panel_area_m2']:.3g} m2; tip r/R = {opts.tip_r_R:g}, "
        f"radial spacing {opts.radial_spacing}, chordwise {opts.chordwise_spacing}",
    ]


def run(args) -> int:
    case = load_case(args.case)
    propeller = load_propeller(case)
    opts = mesh_options_from_args(case, args,
                                  zero_tip_chord=radial.has_zero_tip_chord(propeller.table))
    if args.out is not None and not args.force:
        prepare_output_dir(args.out, COMMAND, FILES, force=False)   # refuse early, cheaply
    mesh = M.build_mesh_compiled(propeller, opts)
    M.check_mesh(mesh, case.file)                       # every error before anything is written
    from diffprop.io import export

    triangles = export.body_triangles(mesh)             # the STL's welded closed surface
    stats = M.mesh_stats(mesh)
    derived = _derived_lines(propeller)
    out = prepare_output_dir(args.out, COMMAND, FILES, force=args.force)

    from diffprop.plots import geometry as plots

    name = propeller.name
    for fname, fig in (("geometry_3d.png", plots.plot_panels_3d(mesh, name)),
                       ("geometry_wake.png", plots.plot_wake_3d(mesh, name)),
                       ("geometry_outline.png", plots.plot_expanded_outline(propeller, name)),
                       ("geometry_radial.png", plots.plot_radial_distributions(propeller, name))):
        atomic_savefig(fig, out / fname, dpi=130)
        import matplotlib.pyplot as plt

        plt.close(fig)
    export.write_stl(out / "propeller.stl", mesh, triangles=triangles)
    export.write_vtu(out / "panels.vtu", mesh)
    export.write_offsets_csv(out / "offsets.csv", mesh)
    hand = "right" if propeller.rotation == 1 else "left"
    print(f"propeller {name}: Z = {propeller.blades}, D = {float(propeller.diameter_m):g} m, "
          f"hub r/R = {float(propeller.hub_radius_ratio):g}, {hand}-handed, "
          f"{propeller.thickness_form} + {propeller.meanline}")
    print("derived quantities:")
    print("\n".join(derived))
    print(f"mesh {mesh_label(opts)}:")
    print("\n".join(_stats_lines(stats, mesh, opts)))
    print(f"wrote {len(FILES)} files to {out}: {', '.join(FILES)}")
    return 0
