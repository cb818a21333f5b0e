"""Contact force across the window's process boundary (outputs/process_output.py,
outputs/process_child.py): what is refused, and where. The press itself, held on a compliant
plate in the child, is tests/test_gui_contact_force.py's."""

from __future__ import annotations

import pytest

from errors import InputError
from outputs import make_output


@pytest.fixture(scope="module")
def none_output(er50):
    output = make_output("none", er50, isolated=True)
    output.open(start_q=er50.home)
    yield output
    output.close()


def test_the_none_output_s_child_refuses_a_press_and_stays_unpressed(none_output):
    with pytest.raises(InputError, match="the none output cannot press with a force; "
                                         "allowed on sim"):
        none_output.press(50.0, [0, 0, -1])
    assert none_output.pressing is None and none_output.contact_view() is None
    assert none_output.press(None) is None  # off is nothing to refuse


@pytest.mark.parametrize(("force_n", "direction", "found"), [
    (0.5, [0, 0, -1], "contact force 0.5 N: allowed 1 <= force <= 500 N"),
    (float("nan"), [0, 0, -1], "contact force nan N"),
    (50.0, [0, 0, 0], "contact dir must be a non-zero vector"),
])
def test_a_bad_press_is_refused_before_it_reaches_the_child(none_output, force_n, direction,
                                                           found):
    with pytest.raises(InputError, match=found):
        none_output.press(force_n, direction)
    assert none_output.pressing is None
