"""The report's Chapter 8 sections (mapping and navigation on the twin): run the experiments and
turn their metrics into tables beside what the thesis reports (spec experiments.md, algorithms.md)."""

from __future__ import annotations

from functools import partial

from experiments.runner import Results, report_sections

RESYNC = ("resync-translation", "resync-rotation", "resync-both")
BEHAVIOUR = ("behaviour-mapping-rect", "behaviour-navigation-rect", "behaviour-mapping-circle",
             "behaviour-navigation-circle", "active-linking")
MESH = ("mesh-search-rect", "mesh-search-circle")
CHAPTER_8 = RESYNC + BEHAVIOUR + MESH


def _cm(metres: float) -> str:
    return f"{100 * metres:.1f} cm"


def resync_section(name: str, m: dict) -> list[str]:
    d = m["disturbance"]
    after = m["visits"][m["disturbed_after_visit"]]  # the first visit after the disturbance
    settled = next((v["visit"] for v in m["visits"][m["disturbed_after_visit"]:]
                    if v["true_error_m"] < 0.05 and abs(v["true_angle_error_deg"]) < 3.0), None)
    return [
        "| measure | twin |", "| --- | --- |",
        f"| disturbance after visit {m['disturbed_after_visit']} | {_cm(d['x_m'])} right, {_cm(d['y_m'])} up, "
        f"{d['theta_deg']:.0f} deg anticlockwise |",
        f"| first correction after it (x, y, angle) | {_cm(after['correction_x_m'])}, {_cm(after['correction_y_m'])}, "
        f"{after['correction_theta_deg']:.1f} deg |",
        f"| first visit back within 5 cm and 3 deg of the truth | {settled if settled is not None else 'never'} |",
        f"| after {len(m['visits'])} visits: true error | {_cm(m['final_true_error_m'])}, "
        f"{m['final_true_error_deg']:.1f} deg |",
        f"| collisions | {m['collisions']} |",
        "", "The thesis (§8.2): with K = 0.5 each visit halves the error the node shows; the accumulated angular",
        "correction climbs to the turn made and the x, y corrections die away within a few visits of the disturbance.",
        "", f"![{name}]({name}/corrections.png)",
    ]


def behaviour_section(name: str, m: dict) -> list[str]:
    variant = name.rsplit("-", 1)[1]
    return [
        "| measure | twin |", "| --- | --- |",
        f"| nodes, links, triangles | {m['nodes']}, {m['links']}, {m['triangles']} |",
        f"| the map's coverage after {m['sim_time_s']:.0f} s | {m['coverage']:.2f} |",
        f"| collisions | {m['collisions']} |",
        "", "The thesis (§8.3): avoid plus coverage grows the map from the first triangle; coverage rises and tails off.",
        "", f"![{name}]({name}/map_{variant}.png)",
    ]


def _navigation_rows(m: dict, first: str = "without correction", second: str = "with K_xy = K_theta = 0.5") -> list[str]:
    def row(label: str, n: dict) -> str:
        collision = "none" if n["collision_visit"] is None else f"at visit {n['collision_visit']}"
        return (f"| {label} | {n['visits']} | {_cm(n['max_true_error_m'])}, {n['max_true_angle_error_deg']:.1f} deg | "
                f"{_cm(n['max_estimated_error_m'])}, {n['max_estimated_angle_error_deg']:.1f} deg | {collision} |")

    return ["| run | visits | largest true error | largest error seen at a node | collision |",
            "| --- | --- | --- | --- | --- |", row(first, m["without_correction"]), row(second, m["with_correction"])]


def navigation_section(name: str, m: dict) -> list[str]:
    mapping = m["mapping"]
    how = ("least visited node by A*; the first block without correction, then the same number with it, in one run"
           if name.endswith("rect") else "the saved map loaded at the start; every node in order of creation, round and round")
    return [
        f"Map: {mapping['nodes']} nodes, {mapping['links']} links after {mapping['sim_time_s']:.0f} s of exploration. "
        f"Navigation: {how}.", "",
        *_navigation_rows(m),
        "", "The thesis (§8.3): without correction the errors grow with the distance driven; with it they stay bounded",
        "by the errors frozen into the map when its nodes were made.", "",
        f"![{name} errors]({name}/errors.png)",
    ]


def active_linking_section(name: str, m: dict) -> list[str]:
    return [
        "| measure | twin |", "| --- | --- |",
        f"| map from coverage exploration ({m['sim_time_s']:.0f} s) | {m['nodes']} nodes, {m['links_before']} links |",
        f"| separate pieces before, after | {m['components_before']}, {m['components_after']} |",
        f"| connectivity (path through the map over straight distance) before, after | "
        f"{m['connectivity_before']:.2f}, {m['connectivity_after']:.2f} |",
        f"| links added; crossing the object or a wall | {m['links_added']}; {m['illegal_links_added']} |",
        "", "The thesis (§8.3): branches that see each other across free space are linked; a link added across an",
        "object is removed when navigation sticks on it.", "",
        f"![{name}]({name}/active_linking.png)",
    ]


def mesh_section(name: str, m: dict) -> list[str]:
    variant = name.rsplit("-", 1)[1]
    return [
        "| measure | twin |", "| --- | --- |",
        f"| spacing, clearance | {100 * m['spacing_m']:.0f} cm, {100 * m['clearance_m']:.0f} cm |",
        f"| search complete (no potential vertex left) | {'yes' if m['complete'] else 'no'}, after {m['sim_time_s']:.0f} s |",
        f"| nodes, triangles; vertices marked object in the way | {m['nodes']}, {m['triangles']}; {m['object_in_the_way']} |",
        f"| collisions while mapping | {m['mapping_collisions']} |",
        "",
        *_navigation_rows(m),
        "", "The thesis (§8.4): the search maps until no potential vertex remains; navigation is collision free while",
        "the positional error stays under the clearance.", "",
        f"![{name}]({name}/map_{variant}.png)", "", f"![{name} errors]({name}/errors.png)",
    ]


TITLES = {
    "resync-translation": ("§8.2 re-synchronising map and environment: translation", resync_section),
    "resync-rotation": ("§8.2 re-synchronising map and environment: rotation", resync_section),
    "resync-both": ("§8.2 re-synchronising map and environment: translation and rotation", resync_section),
    "behaviour-mapping-rect": ("§8.3 behaviour-based mapping, the rectangle", behaviour_section),
    "behaviour-navigation-rect": ("§8.3 navigation on the behaviour-made map, the rectangle", navigation_section),
    "behaviour-mapping-circle": ("§8.3 behaviour-based mapping, round the circular object", behaviour_section),
    "behaviour-navigation-circle": ("§8.3 navigation on the behaviour-made map, round the circular object",
                                    navigation_section),
    "active-linking": ("§8.3 active linking", active_linking_section),
    "mesh-search-rect": ("§8.4 exhaustive mesh search, the rectangle", mesh_section),
    "mesh-search-circle": ("§8.4 exhaustive mesh search, round the circular object", mesh_section),
}


def chapter_8(results: Results) -> list[str]:
    """The report's Chapter 8 lines, from the experiments' metrics."""
    lines = ["## Chapter 8: mapping and navigation on the twin", ""]

    def section_of(name: str):
        title, section = TITLES[name]
        return title, partial(section, name)

    return lines + report_sections(results, CHAPTER_8, section_of)
