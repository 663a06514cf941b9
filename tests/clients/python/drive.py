"""Drives a real splinetrack server through the Python client generated from its OpenAPI document.

Usage: python drive.py BASE_URL (the generated package `splinetrack_client` on the path).

Every call goes through a generated function with a typed request model, and every answer must
parse into the model the document names for its status: a map decomposed and a route planned on
a ROS map_server occupancy grid (a PGM in map_server's trinary colours, 0.05 m a cell, with an
unknown border, walls, doors and shelves), a fleet planned on the same grid, a stored scenario's
controller, its C header, its trajectory as JSON and as CSV, and pictures as SVG. The script
exits non-zero with a message at the first answer that is not what the document promises.
"""

from __future__ import annotations

import base64
import csv
import io
import sys
from typing import Any, TypeVar

import httpx

from splinetrack_client import Client
from splinetrack_client.api.planning import decompose, fleet_plan, plan, plot_document
from splinetrack_client.api.scenarios import (
    controller,
    controller_header,
    fetch,
    plot,
    trajectory,
    trajectory_csv,
)
from splinetrack_client.models import (
    ControllerDoc,
    DecomposeReport,
    DecomposeRequestDoc,
    ExtentDoc,
    FleetPlanReport,
    FleetPlanRequestDoc,
    MapNotesDoc,
    PlanReport,
    PlanRequestDoc,
    Problem,
    SolveReport,
    TrajectoryDoc,
)
from splinetrack_client.types import Response, Unset

T = TypeVar("T")

RESOLUTION = 0.05  # m a cell
ORIGIN = [-2.0, -1.5, 0.0]  # the grid's bottom-left corner in the map frame
WIDTH, HEIGHT = 240, 160  # cells: a 12 m x 8 m hall


# a fleet's separation is certified by tubes (docs/fleets.md)
FLEET_PARAMETERS = {
    "clearance": 0.3,
    "certificate": "tube",
    "tube_radius": 0.12,
    "max_speed": 2.0,
    "disturbance_bound": 0.05,
}


def ros_map() -> bytes:
    """A map_server PGM (P5): 254 free, 0 occupied, 205 unknown; the top row is the far edge.

    The hall: an unknown margin, a wall around, a wall across x = 6 m with two doors, and two
    shelves in the western room.
    """
    unknown, wall, free = 205, 0, 254
    rows = [[free] * WIDTH for _ in range(HEIGHT)]

    def fill(x0: float, y0: float, x1: float, y1: float, value: int) -> None:
        # metres from the grid's corner, y up; rows are written top down
        for j in range(int(y0 / RESOLUTION), int(y1 / RESOLUTION)):
            for i in range(int(x0 / RESOLUTION), int(x1 / RESOLUTION)):
                rows[HEIGHT - 1 - j][i] = value

    fill(0, 0, 12, 8, unknown)
    fill(0.2, 0.2, 11.8, 7.8, wall)
    fill(0.4, 0.4, 11.6, 7.6, free)
    fill(6.0, 0.4, 6.2, 7.6, wall)
    fill(6.0, 1.2, 6.2, 2.6, free)  # south door
    fill(6.0, 5.0, 6.2, 6.4, free)  # north door
    fill(1.5, 2.0, 4.5, 2.6, wall)  # shelves
    fill(1.5, 5.0, 4.5, 5.6, wall)
    header = f"P5\n# a hall\n{WIDTH} {HEIGHT}\n255\n".encode()
    return header + bytes(v for row in rows for v in row)


def grid_map() -> dict[str, Any]:
    return {
        "occupancy_grid": {
            "image": base64.b64encode(ros_map()).decode(),
            "resolution": RESOLUTION,
            "origin": ORIGIN,
            "negate": False,
            "occupied_thresh": 0.65,
            "free_thresh": 0.196,
        }
    }


def parsed(what: str, r: Response[Any], kind: type[T]) -> T:
    """The answer, which must be a 200 of `kind`."""
    if r.status_code != 200 or not isinstance(r.parsed, kind):
        detail = r.parsed.to_dict() if isinstance(r.parsed, Problem) else r.content[:400]
        sys.exit(f"{what}: {r.status_code}, not a {kind.__name__}: {detail!r}")
    return r.parsed


def check(what: str, ok: bool, detail: object = "") -> None:
    if not ok:
        sys.exit(f"{what}: {detail}")
    print(f"ok: {what}")


def main(base: str) -> None:
    client = Client(base_url=base, raise_on_unexpected_status=True, timeout=httpx.Timeout(120.0))

    cells = parsed(
        "decompose a ROS grid",
        decompose.sync_detailed(
            client=client, body=DecomposeRequestDoc.from_dict({"map": grid_map()})
        ),
        DecomposeReport,
    )
    check("the grid's free space is cut into cells", len(cells.cells) >= 4, len(cells.cells))
    # the hall's free area, less walls, shelves and the simplification's margin
    check("its free area is the hall's", 60.0 < cells.free_area < 83.0, cells.free_area)
    extent = cells.map_.extent if isinstance(cells.map_, MapNotesDoc) else None
    check(
        "the answer echoes the grid's extent",
        isinstance(extent, ExtentDoc)
        and (extent.min_, extent.max_) == ([-2.0, -1.5], [10.0, 6.5]),
        extent.to_dict() if isinstance(extent, ExtentDoc) else extent,
    )

    # the robot starts (map frame) in the western room and ends in the eastern one, via a door
    start, goal = [0.0, 0.0], [8.5, 5.0]
    routed = parsed(
        "plan on the ROS grid",
        plan.sync_detailed(
            client=client,
            body=PlanRequestDoc.from_dict(
                {
                    "map": grid_map(),
                    "start": start,
                    "goal": goal,
                    "speed": 0.8,
                    "parameters": {"clearance": 0.3},
                }
            ),
        ),
        PlanReport,
    )
    check(
        "the plan is certified",
        routed.result.status.value == "certified",
        routed.result.status,
    )
    scenario_id = routed.result.id

    stored = parsed(
        "fetch the plan's scenario", fetch.sync_detailed(id=scenario_id, client=client), SolveReport
    )
    check("it is the plan's", stored.id == scenario_id, stored.id)

    bundle = parsed(
        "its controller", controller.sync_detailed(id=scenario_id, client=client), ControllerDoc
    )
    check(
        "one controller segment a cell",
        len(bundle.segments) == len(routed.scenario.cells),
        (len(bundle.segments), len(routed.scenario.cells)),
    )
    header = parsed(
        "its C header", controller_header.sync_detailed(id=scenario_id, client=client), str
    )
    check("the header is C", "#include" in header, header[:80])

    table = parsed(
        "its trajectory as JSON",
        trajectory.sync_detailed(id=scenario_id, client=client, dt=0.5),
        TrajectoryDoc,
    )
    text = parsed(
        "its trajectory as CSV",
        trajectory_csv.sync_detailed(id=scenario_id, client=client, dt=0.5),
        str,
    )
    rows = list(csv.reader(io.StringIO(text)))
    check("the CSV has the JSON's columns", rows[0] == table.columns, (rows[0], table.columns))
    check(
        "and its samples",
        len(rows) - 1 == len(table.samples),
        (len(rows) - 1, len(table.samples)),
    )
    first = [float(x) for x in rows[1]]
    check("the CSV starts where the JSON does", first == table.samples[0], first)

    svg = parsed(
        "the scenario's picture", plot.sync_detailed(id=scenario_id, client=client), str
    )
    check("the picture is SVG", "<svg" in svg[:200], svg[:80])

    fleet_request = FleetPlanRequestDoc.from_dict(
        {
            "map": grid_map(),
            "speed": 0.8,
            "parameters": FLEET_PARAMETERS,
            "robots": [
                {"id": "west-east", "start": [0.0, 0.0], "goal": [8.5, 0.5]},
                {"id": "east-west", "start": [8.5, 4.5], "goal": [0.0, 4.5]},
                {"id": "north", "start": [1.0, 5.5], "goal": [7.5, 5.5]},
            ],
        }
    )
    fleet = parsed(
        "plan a fleet on the ROS grid",
        fleet_plan.sync_detailed(client=client, body=fleet_request),
        FleetPlanReport,
    )
    check("every robot has a route", len(fleet.robots) == 3, len(fleet.robots))
    for robot in fleet.robots:
        member = parsed(
            f"robot {robot.id}'s scenario",
            fetch.sync_detailed(id=robot.plan.result.id, client=client),
            SolveReport,
        )
        check(f"robot {robot.id} is certified", member.status.value == "certified", member.status)

    picture = parsed(
        "the fleet's picture",
        plot_document.sync_detailed(client=client, body=fleet_request),
        str,
    )
    check("the fleet's picture is SVG", "<svg" in picture[:200], picture[:80])

    # a refusal parses as the problem document the OpenAPI document names
    bad = fleet_plan.sync_detailed(
        client=client,
        body=FleetPlanRequestDoc.from_dict(
            {
                "map": grid_map(),
                "speed": 0.8,
                "parameters": FLEET_PARAMETERS,
                "robots": [
                    {"id": "in-a-shelf", "start": [1.0, 1.0], "goal": [8.5, 0.5]},
                    {"id": "off-the-map", "start": [8.5, 4.5], "goal": [40.0, 4.5]},
                ],
            }
        ),
    )
    problem = bad.parsed
    check("a bad fleet is a 422 problem", bad.status_code == 422 and isinstance(problem, Problem))
    assert isinstance(problem, Problem)
    errors = [] if isinstance(problem.errors, Unset) else problem.errors
    said = {e.pointer: e.message for e in errors}
    check("naming both robots", sorted(said) == ["/robots/0/start", "/robots/1/goal"], said)
    check("the start inside an obstacle", "inside an obstacle" in said["/robots/0/start"], said)
    check("the goal off the map, with its extent", "off the map" in said["/robots/1/goal"], said)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: drive.py BASE_URL")
    main(sys.argv[1])
