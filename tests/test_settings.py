"""settings: the one way a tunable is declared, described and overridden from --set."""

from dataclasses import dataclass

import pytest

from sdanc_ground.errors import UsageError
from sdanc_ground.settings import describe, override, setting


@dataclass(frozen=True)
class Demo:
    limit_w: float = setting(2.5, "the stability limit", unit="W", lo=0.0)
    count: int = setting(3, "a count", lo=1, hi=10)
    enabled: bool = setting(True, "a switch")
    form: str = setting("a", "a choice", choices=("a", "b"))
    optional: float | None = setting(None, "may be absent", lo=0.0)


def test_override_coerces_each_type():
    got = override(Demo(), {"limit_w": "3", "count": "5", "enabled": "false", "form": "b",
                            "optional": "1.5"}, "detectors.demo")
    assert got == Demo(3.0, 5, False, "b", 1.5)
    assert Demo() == Demo(2.5, 3, True, "a", None)  # the original is untouched


@pytest.mark.parametrize("values, words", [
    ({"limit_w": "abc"}, "expected a number"),
    ({"limit_w": "nan"}, "finite"),
    ({"limit_w": "1e400"}, "finite"),
    ({"limit_w": "true"}, "expected a number"),
    ({"limit_w": True}, "expected a number"),
    ({"limit_w": "-1"}, "outside"),
    ({"count": "11"}, "outside"),
    ({"count": "1.5"}, "integer"),
    ({"count": str(2**70)}, "outside"),
    ({"enabled": "1"}, "true or false"),
    ({"form": "c"}, "not one of"),
    ({"limit_w": {"a": 1}}, "table"),
    ({"nope": 1}, "unknown key 'detectors.demo.nope'"),
])
def test_override_refuses_with_the_key_named(values, words):
    with pytest.raises(UsageError) as info:
        override(Demo(), values, "detectors.demo")
    message = str(info.value)
    assert words in message
    assert "detectors.demo." in message and "\n" not in message


def test_describe_lists_reason_unit_and_range():
    rows = {r.name: r for r in describe(Demo)}
    assert list(rows) == ["limit_w", "count", "enabled", "form", "optional"]
    assert rows["limit_w"].unit == "W" and rows["limit_w"].reason == "the stability limit"
    assert rows["limit_w"].lo == 0.0 and rows["count"].hi == 10
    assert rows["optional"].kind == "float" and rows["form"].choices == ("a", "b")
