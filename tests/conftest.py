import sys
from pathlib import Path

# the golden runs' definitions (tests/golden/make_golden.py) are importable by the tests
sys.path.insert(0, str(Path(__file__).resolve().parent))
