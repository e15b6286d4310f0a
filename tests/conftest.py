import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from helpers import random_configuration  # noqa: E402


@pytest.fixture
def config():
    return random_configuration()
