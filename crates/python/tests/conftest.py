"""Shared fixtures: the pbbot binary the CLI-equality tests compare against."""

import os
import pathlib

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def pbbot_binary():
    path = pathlib.Path(os.environ.get("PBBOT_BINARY", REPO / "target" / "release" / "pbbot"))
    assert path.is_file(), f"build the CLI first (cargo build --release) or set PBBOT_BINARY; {path} is missing"
    return str(path)


@pytest.fixture(scope="session")
def shipped_models():
    return {
        "prior": str(REPO / "models" / "prior-default.safetensors"),
        "a3c": str(REPO / "models" / "a3c-features.safetensors"),
    }
