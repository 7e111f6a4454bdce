"""The report's sections for the thesis's simulations (Ch 4, Ch 5) on the 2-D simulator
(simulator2d/, the Ch 3 simulator): run the experiments and turn their metrics into tables."""

from __future__ import annotations


from experiments.runner import Results, report_sections

CHAPTER_4 = ("ch4-gcs",)
CHAPTER_5 = ("ch5-basic-map", "ch5-active-linking", "ch5-navigation", "ch5-maze", "compare-2d-twin")


def gcs_section(m: dict) -> list[str]:
    """Ch 4: the samples' sequential correlation and the networks' distortion."""
    last = str(max(m["times_s"]))
    lines = ["| samples | correlation coefficient of x at lag 1 | of the distance d at lag 1 |", "| --- | --- | --- |"]
    for name in ("random", "robot"):
        c = m["correlation"][name]
        lines.append(f"| {name} | {c['x']['correlation_coefficient_lag1']:.3f} | {c['d']['correlation_coefficient_lag1']:.3f} |")
    lines += ["", f"After {last} s of samples (0.5 s apart):", "",
              "| network grown from | nodes | links crossing the object | spread of link lengths |",
              "| --- | --- | --- | --- |"]
    for name, by_time in m["distortion"].items():
        d = by_time[last]
        lines.append(f"| {name.replace('_', ' ')} | {d['nodes']} | {100 * d['crossing_fraction']:.0f}% | "
                     f"{d['link_length_spread']:.2f} |")
    return lines + ["", "The thesis (Ch 4): a robot's samples are strongly correlated in sequence, which distorts the",
                    "network; the shift register and random sampling from a memory bank are its remedies.", "",
                    "![gcs](ch4-gcs/gcs.png)"]


def maze_section(m: dict) -> list[str]:
    """§5.5.4: the search's result and the navigation leg."""
    nav = m["navigation"]
    return [
        "| measure | value |", "| --- | --- |",
        f"| the search judged the map complete (coverage tailed off) | {'yes' if m['map_complete'] else 'no'}, "
        f"after {m['exploration_time_s']:.0f} s, {m['exploration_collisions']} collisions |",
        f"| nodes, links | {m['nodes']}, {m['links']} |",
        f"| the map's coverage (§5.3) | {m['coverage']:.2f} |",
        f"| free space within delta, within 2 delta of a node (ground truth) | "
        f"{100 * m['free_space_within_delta']:.0f}%, {100 * m['free_space_within_2_delta']:.0f}% |",
        f"| A* from the right side to the bottom left | {'reached' if nav['reached_goal'] else 'NOT reached'}: "
        f"{nav['path_length_m']:.1f} m in {nav['time_s']:.0f} s, {nav['collisions']} collisions, "
        f"{len(nav['removed_links'])} links removed |",
        "", "The thesis (§5.5.4): coverage-directed search maps the maze, then A* navigates it.", "",
        "![maze](ch5-maze/maze.png)",
    ]


def _growth_rows(m: dict) -> list[str]:
    """The map at each snapshot on the 2-D simulator and, where it ran, on the twin."""
    twin = m.get("twin", {}).get("snapshots", {})
    rows = ["| time | 2-D: nodes, links, triangles | connectivity | twin: nodes, links, triangles | connectivity |",
            "| --- | --- | --- | --- | --- |"]

    def cells(g: dict | None) -> str:
        if g is None:
            return "- | -"
        c = "-" if g["connectivity"] is None else f"{g['connectivity']:.2f}"
        return f"{g['nodes']}, {g['links']}, {g['triangles']} | {c}"

    for t in sorted(m["snapshots"], key=float):
        rows.append(f"| {t} s | {cells(m['snapshots'][t])} | {cells(twin.get(t))} |")
    if "twin" in m:
        a, b = m, m["twin"]
        rows += ["", f"Collisions: {a['collisions']} (2-D), {b['collisions']} (twin); the twin drove "
                 f"{b['path_length_m']:.1f} m at up to 8.5 cm/s, the 2-D robot at its force model's speed (up to 0.49 m/s)."]
    return rows


def basic_map_section(m: dict) -> list[str]:
    """§5.5.1: growth under wander and avoid."""
    return [*_growth_rows(m), "", "The thesis (§5.5.1): the map grows round the objects;",
            "branches that see each other are left unlinked, which the connectivity measure shows.", "",
            "![growth](ch5-basic-map/growth.png)"]


def active_linking_section(m: dict) -> list[str]:
    """§5.5.2: the same path with active linking every 50 s."""
    plain = m["without_linking"]
    return [
        "| measure | without active linking | with it every 50 s |", "| --- | --- | --- |",
        f"| links | {plain['links']} | {m['links']} |",
        f"| connectivity (1 is perfect) | {plain['connectivity']:.2f} | {m['connectivity']:.2f} |",
        f"| links added; crossing an object (ground truth) | - | {m['links_added']}; {m['illegal_links_added']} |",
        *([f"| on the twin: links added; crossing an object | - | {m['twin']['links_added']}; "
           f"{m['twin']['illegal_links_added']} |"] if "twin" in m else []),
        "", *_growth_rows(m),
        "", "The thesis (§5.5.2): active linking joins the branches; it can add an illegal link across an object,",
        "which navigation removes later.", "", "![growth](ch5-active-linking/growth.png)"]


def navigation_section(m: dict) -> list[str]:
    """§5.5.3: A* between two goals, links removed when stuck."""
    nav = m["navigation"]
    rows = ["| leg | goal node | reached | time | path | collisions | links removed |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for k, leg in enumerate(nav["legs"], start=1):
        rows.append(f"| {k} | {leg['goal_node']} | {'yes' if leg['reached'] else 'no'} | {leg['time_s']:.0f} s | "
                    f"{leg['path_length_m']:.1f} m | {leg['collisions']} | {len(leg['removed_links'])} |")
    return rows + ["", f"Links removed when the robot stuck: {len(nav['removed_links'])} "
                   f"({nav['removed_links_crossing_objects']} of them across an object). The thesis (§5.5.3): a link "
                   "across an obstacle is removed when the robot sticks on it and the route is planned again.", "",
                   "![navigation](ch5-navigation/navigation.png)"]


def compare_section(m: dict) -> list[str]:
    """The same mapping on the 2-D simulator and the twin."""
    a, b = m["sim2d"], m["twin"]
    rows = [("nodes, links, triangles", lambda d: f"{d['nodes']}, {d['links']}, {d['triangles']}"),
            ("coverage", lambda d: f"{d['coverage']:.2f}"),
            ("path driven", lambda d: f"{d['path_length_m']:.1f} m"),
            ("collisions", lambda d: str(d["collisions"])),
            ("odometric error at the end", lambda d: f"{100 * d['final_odometric_error_m']:.1f} cm"),
            ("readings valid (EERUF)", lambda d: f"{100 * d['valid_reading_fraction']:.0f}%")]
    return ["| after the same 240 s | 2-D simulator | 3-D twin |", "| --- | --- | --- |",
            *[f"| {label} | {f(a)} | {f(b)} |" for label, f in rows],
            "", "What the twin's physics changes: the chips stop the drive while the wheels turn more than 30 degrees",
            "and accelerate at the profile's rate, so the twin drives a fraction of the 2-D robot's path in the same",
            "time; its odometry drifts (misaligned steering belts, wheel slip) where the 2-D estimate is exact; EERUF",
            "rejects some readings and the behaviours carry the last valid ones.", "",
            "![compare](compare-2d-twin/compare.png)"]


SECTIONS_5 = {
    "ch5-basic-map": ("§5.5.1 map growth under wander and avoid", basic_map_section),
    "ch5-active-linking": ("§5.5.2 active linking every 50 s", active_linking_section),
    "ch5-navigation": ("§5.5.3 A* navigation, links removed when stuck", navigation_section),
    "ch5-maze": ("§5.5.4 the maze", maze_section),
    "compare-2d-twin": ("The same mapping run on the 2-D simulator and on the twin", compare_section),
}


def chapters_4_5(results: Results, chapters: tuple[int, ...]) -> list[str]:
    """The report's lines for the chosen simulation chapters, from the experiments' metrics."""
    lines: list[str] = []
    if 4 in chapters:
        lines += ["## Chapter 4: the growing cell structure (2-D simulator)", "",
                  "`twin run ch4-gcs`; metrics in `ch4-gcs/metrics.json`.", ""]
        lines += gcs_section(results.metrics("ch4-gcs")) + [""]
    if 5 in chapters:
        lines += ["## Chapter 5: the thesis's simulations (2-D simulator; the twin too where the room fits)", ""]
        lines += report_sections(results, CHAPTER_5, SECTIONS_5.__getitem__)
    return lines
