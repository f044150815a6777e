"""Figure of docs/wake.md: the uv120 model wake (python3 docs/img/wake_figures.py)."""

from pathlib import Path

from diffprop.io.behind_case import load_powering_case
from diffprop.plots.wake import plot_wake_field

HERE = Path(__file__).parent

if __name__ == "__main__":
    pc = load_powering_case("uv120")
    plot_wake_field(pc.wake, HERE / "wake_uv120.png",
                    title="uv120 cruciform model wake, w = 0.35, seen from aft "
                          "(0 deg = 12 o'clock, clockwise)")
    print(f"wrote {HERE / 'wake_uv120.png'}")
