"""The Khronos glTF validator (npm gltf-validator, under node) on a file: its report's messages.

The set-up installs the validator (scripts/setup/gltf_validator.sh) and links it as
build/gltf-validator; SDSTYLIZE_GLTF_VALIDATOR names another copy.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

_SCRIPT = r"""
const fs = require("fs"), path = require("path");
const validator = require(process.argv[1]);
const file = process.argv[2];
const bytes = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(bytes, {
  uri: path.basename(file), maxIssues: 200,
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    const at = path.join(path.dirname(file), decodeURIComponent(uri));
    try { resolve(new Uint8Array(fs.readFileSync(at))); }
    catch (e) { reject(e.toString()); }
  }),
}).then((report) => console.log(JSON.stringify(report)),
        (error) => { console.error(String(error)); process.exit(1); });
"""


def validator_path() -> Path:
    configured = os.environ.get("SDSTYLIZE_GLTF_VALIDATOR")
    path = (
        Path(configured)
        if configured
        else Path(__file__).resolve().parents[2] / "build/gltf-validator"
    )
    if not (path / "package.json").is_file():
        raise FileNotFoundError(
            f"no gltf-validator at {path}: run make setup (scripts/setup/gltf_validator.sh)"
        )
    return path


def validate(file: str | os.PathLike[str]) -> dict:
    """The validator's report of `file` (its "issues" hold numErrors and the messages)."""
    node = shutil.which("node")
    if node is None:
        raise FileNotFoundError("node is not installed: run make setup")
    done = subprocess.run(
        [node, "-e", _SCRIPT, str(validator_path()), str(file)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"gltf-validator failed on {file}: {done.stderr.strip()}")
    return json.loads(done.stdout)


def errors(file: str | os.PathLike[str]) -> list[str]:
    """The validator's errors on `file` (severity 0), as 'CODE at POINTER: message'."""
    report = validate(file)
    return [
        f"{m['code']} at {m.get('pointer', '')}: {m['message']}"
        for m in report["issues"]["messages"]
        if m["severity"] == 0
    ]
