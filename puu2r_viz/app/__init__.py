"""Browser app (viser). Placeholder until the app is built."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `puu2r-viz` and `python app.py`."""
    print("app not built yet")
    return 0
