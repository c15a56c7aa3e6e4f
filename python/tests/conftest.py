import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def seaway_bin() -> pathlib.Path:
    """The CLI built by the README's test command (`cargo test --workspace --release`)."""
    p = pathlib.Path(os.environ.get("SEAWAY_BIN", ROOT / "target" / "release" / "seaway"))
    if not p.exists():
        pytest.fail(f"{p} is missing: build it with `cargo build --release` (or set SEAWAY_BIN)")
    return p
