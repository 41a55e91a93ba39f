"""The mass rules against the real masses of YCB objects (docs/objects.md, Physics).

``python experiments/mass_rule.py [--shared ../shared]`` prints the table of docs/objects.md:
per object the real mass and the masses of the pre-issue-45 rule (1000 kg/m^3 x the solid),
the paper's protocol (980 kg/m^3 x the solid) and the shell rule, then the summary and the shell
rule's sensitivity to its wall thickness. No coacd: the pipeline's load, scale and mass steps.
"""

from __future__ import annotations

import argparse
import pathlib

import numpy as np

from graspxl_jax.objects import ObjectConfig
from graspxl_jax.objects.load import clean_mesh
from graspxl_jax.objects.prepare import as_labelled_mesh, mass_properties, scaled

YCB_GRAMS = {
    # Calli et al., "Benchmarking in Manipulation Research: The YCB Object and Model Set and
    # Benchmarking Protocols", IEEE RAM 2015, Table 1: the single objects of ../shared/objects/ycb
    # (sets such as the marbles, wood blocks, airplane and duplo parts are left out).
    "002_master_chef_can": 414,
    "008_pudding_box": 187,
    "012_strawberry": 18,
    "013_apple": 68,
    "014_lemon": 29,
    "015_peach": 33,
    "016_pear": 49,
    "017_orange": 47,
    "018_plum": 25,
    "022_windex_bottle": 1022,
    "026_sponge": 6.2,
    "028_skillet_lid": 652,
    "029_plate": 279,
    "030_fork": 34,
    "031_spoon": 30,
    "032_knife": 31,
    "033_spatula": 51.5,
    "036_wood_block": 729,
    "038_padlock": 208,
    "042_adjustable_wrench": 252,
    "043_phillips_screwdriver": 97,
    "044_flat_screwdriver": 98.4,
    "048_hammer": 665,
    "050_medium_clamp": 59,
    "052_extra_large_clamp": 202,
    "053_mini_soccer_ball": 123,
    "054_softball": 191,
    "055_baseball": 148,
    "056_tennis_ball": 58,
    "057_racquetball": 41,
    "058_golf_ball": 46,
    "059_chain": 98,
    "061_foam_brick": 28,
    "062_dice": 5.2,
    "065-a_cups": 13,
    "065-b_cups": 14,
    "065-c_cups": 17,
    "065-d_cups": 19,
    "065-e_cups": 21,
    "065-f_cups": 26,
    "065-g_cups": 28,
    "065-h_cups": 31,
    "065-i_cups": 35,
    "065-j_cups": 38,
    "071_nine_hole_peg_test": 1435,
    "077_rubiks_cube": 94.5,
}

RULES = {
    "old": ObjectConfig(apply_filter=False, mass_rule="paper", density=1000.0),
    "paper": ObjectConfig(apply_filter=False, mass_rule="paper"),
    "shell": ObjectConfig(apply_filter=False),
}


def _mass(mesh, config: ObjectConfig):
    factor, _, _, surface, closed, reference, method = scaled(mesh, config)
    props, _ = mass_properties(config, mesh, surface, closed, reference, method, factor)
    return props


def _summary(masses: np.ndarray, real: np.ndarray) -> str:
    e = np.log(masses / real)
    return (
        f"{np.exp(np.median(np.abs(e))):.2f} | {np.mean(np.abs(e) < np.log(2)) * 100:.0f} % | "
        f"{np.exp(np.median(e)):.2f} | {np.exp(np.abs(e).max()):.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--shared", type=pathlib.Path, default=pathlib.Path("../shared"))
    args = parser.parse_args()
    meshes = {
        n: clean_mesh(as_labelled_mesh(args.shared / "objects" / "ycb" / f"{n}.ply"))
        for n in YCB_GRAMS
    }
    real = np.array(list(YCB_GRAMS.values())) / 1000
    masses = {k: [] for k in RULES}
    print("| object | real (g) | old (g) | paper (g) | shell (g) | shell: solid, model |")
    print("|---|---|---|---|---|---|")
    for name, mesh in meshes.items():
        props = {k: _mass(mesh, c) for k, c in RULES.items()}
        for k, p in props.items():
            masses[k].append(p.mass)
        grams = " | ".join(f"{props[k].mass * 1000:.0f}" for k in RULES)
        shell = props["shell"]
        print(f"| {name} | {YCB_GRAMS[name]:g} | {grams} | {shell.method}, {shell.model} |")
    print("\n| rule | median error (factor) | within 2x | median ratio | worst (factor) |")
    print("|---|---|---|---|---|")
    for k in RULES:
        print(f"| {k} | {_summary(np.array(masses[k]), real)} |")
    print("\n| wall_thickness | median error (factor) | within 2x | median ratio | worst |")
    print("|---|---|---|---|---|")
    for t in (0.002, 0.003, 0.004, 0.005, 0.006):
        config = RULES["shell"].replace(wall_thickness=t)
        m = np.array([_mass(mesh, config).mass for mesh in meshes.values()])
        print(f"| {t * 1000:.0f} mm | {_summary(m, real)} |")


if __name__ == "__main__":
    main()
