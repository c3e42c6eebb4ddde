"""Write the student edition of the course: the notebooks without their solutions (``make student``).

    python scripts/student.py [--out student]

Each exercise keeps its stub and its check cell; the solution cells (tagged ``solution``, collapsed
at the end of each notebook in the solved edition under ``notebooks/``) are removed, and so are
all outputs. Open the result with ``make lab STUDENT=1`` or ``jupyter lab student``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from zpt_lib.notebook import write_student_edition  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=str(ROOT / "student"), help="the folder to write (default: student/)")
    args = parser.parse_args(argv)
    written = write_student_edition(ROOT / "notebooks", args.out)
    print(f"wrote {len(written)} student notebooks to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
