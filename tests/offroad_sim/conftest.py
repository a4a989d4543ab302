import pytest

from terrains import TerrainSpec


@pytest.fixture
def slope_spec() -> TerrainSpec:
    """An 8 m x 4 m layout tall enough for a 30 degree ramp."""
    return TerrainSpec(kind="concrete", size_x=8.0, size_y=4.0, cell_size=0.05, height_scale=4.0, friction=0.9)
