"""Writing a benchmark's results: JSON to stdout and, atomically, to a file."""

import json
import os


def report(result, out=None):
    """Prints `result` as JSON and, with `out`, writes it there (temp file + rename)."""
    text = json.dumps(result, indent=2)
    if out:
        tmp = out + ".tmp"
        with open(tmp, "w") as f:
            f.write(text + "\n")
        os.replace(tmp, out)
    print(text)
