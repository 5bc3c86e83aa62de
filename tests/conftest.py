import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))


@pytest.fixture
def fake_dataset(tmp_path):
    from fake_data import write_fake_dataset

    return write_fake_dataset(tmp_path / "ds")
