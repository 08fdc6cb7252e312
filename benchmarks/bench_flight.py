"""Flight controller cost per update (us), as ``aersom-twin bench`` reports it
(``flight_controller_us``). Run: .venv/bin/python benchmarks/bench_flight.py [--json]"""

from __future__ import annotations

import json
import sys

from aersom_twin.control.flight import flight_controller_us


def main() -> None:
    us = flight_controller_us()
    if "--json" in sys.argv:
        print(json.dumps({"flight_controller_us": round(us, 2)}))
    else:
        print(f"flight controller update: {us:.1f} us (200 Hz -> {us * 200 / 1e4:.2f} % of one core)")


if __name__ == "__main__":
    main()
