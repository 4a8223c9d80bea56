"""StyleParams validation, sweep ranges and the style tables."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lcpersona.errors import ParameterError
from lcpersona.params import (
    PAPER_TABLE,
    PARAM_NAMES,
    SWEEP_RANGES,
    Level,
    ParamRange,
    Style,
    StyleParams,
    StyleTable,
    admissible_range,
)

NORMAL_L1 = PAPER_TABLE[(Style.NORMAL, Level.L1)]


def _msg(field: str, interval: str, got: str) -> str:
    return f"The {field!r} parameter of StyleParams must be a float in the range {interval}. Got {got} instead."


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("w_v", -1.0, _msg("w_v", "[0.1, 3000] or 0", "-1.0")),
        ("w_v", 1e300, _msg("w_v", "[0.1, 3000] or 0", "1e+300")),
        ("w_v", 1e-300, _msg("w_v", "[0.1, 3000] or 0", "1e-300")),
        ("w_dddl", -0.5, _msg("w_dddl", "[30, 5e+06] or 0", "-0.5")),
        ("a_min", 0.0, _msg("a_min", "[-15, -0.25]", "0.0")),
        ("a_min", 1.5, _msg("a_min", "[-15, -0.25]", "1.5")),
        ("a_min", -20.0, _msg("a_min", "[-15, -0.25]", "-20.0")),
        ("a_max", 0.0, _msg("a_max", "[0.25, 15]", "0.0")),
        ("a_max", -2.0, _msg("a_max", "[0.25, 15]", "-2.0")),
        ("dl_max", 0.0, _msg("dl_max", "[0.04, 40]", "0.0")),
        ("delta_adc", -0.1, _msg("delta_adc", "[0, 10]", "-0.1")),
        ("delta_adc", 11.0, _msg("delta_adc", "[0, 10]", "11.0")),
        ("w_l", float("nan"), _msg("w_l", "[0.001, 400] or 0", "nan")),
        ("w_l", 10**400, _msg("w_l", "[0.001, 400] or 0", "an integer of 401 digits")),
    ],
)
def test_invalid_parameter_names_field_range_and_value(field: str, value: float, message: str) -> None:
    with pytest.raises(ValueError) as info:
        NORMAL_L1.replace(**{field: value})
    assert str(info.value) == message


def test_admissible_ranges_are_the_sweep_ranges_widened_by_the_stated_factors() -> None:
    for name, r in SWEEP_RANGES.items():
        low, high, zero = admissible_range(name)
        assert low <= r.low and r.high <= high
        if name.startswith("w_"):
            assert (low, high, zero) == pytest.approx((r.low / 100, r.high * 100, True))
    assert admissible_range("dl_max") == pytest.approx((0.04, 40.0, False))
    # every shipped row lies inside
    for table in (PAPER_TABLE, StyleTable.load("derived")):
        assert len(table) == 9


def test_the_path_qp_needs_a_curvature_weight() -> None:
    NORMAL_L1.replace(w_ddl=0.0)  # one of the two is enough
    NORMAL_L1.replace(w_dddl=0.0)
    with pytest.raises(ParameterError, match=r"'w_ddl' and 'w_dddl' parameters of StyleParams cannot both be 0"):
        NORMAL_L1.replace(w_ddl=0.0, w_dddl=0.0)


def test_non_numeric_parameter_is_rejected() -> None:
    with pytest.raises(ParameterError, match=r"The 'w_s' parameter of StyleParams must be a float; a quoted string"):
        StyleParams.from_mapping({**NORMAL_L1.to_dict(), "w_s": "x"})
    # a CSV has only strings: there a numeric string is a number, a word is not
    assert StyleParams.from_mapping({**NORMAL_L1.to_dict(), "w_s": "0.7"}, strings=True).w_s == 0.7
    with pytest.raises(ParameterError, match=r"must be a float in the range .* Got nan instead"):
        StyleParams.from_mapping({**NORMAL_L1.to_dict(), "w_s": "nan"}, strings=True)


def test_boundary_values_are_accepted() -> None:
    p = NORMAL_L1.replace(w_l=0.0, delta_adc=0.0)
    assert p.w_l == 0.0 and p.delta_adc == 0.0


def test_params_are_frozen_and_keyword_only() -> None:
    with pytest.raises(AttributeError):
        NORMAL_L1.w_l = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        StyleParams(0.6, 30, 0.3, 0.2, -3, 3, 3, 5, 200, 5000, 0.5, 3)  # type: ignore[misc]


def test_from_mapping_reports_missing_and_unknown_names() -> None:
    data = NORMAL_L1.to_dict()
    del data["w_ddl"]
    with pytest.raises(ParameterError, match=r"missing parameter\(s\) w_ddl"):
        StyleParams.from_mapping(data)
    with pytest.raises(ParameterError, match=r"unknown parameter\(s\) w_q"):
        StyleParams.from_mapping({**NORMAL_L1.to_dict(), "w_q": 1.0})


def test_sweep_ranges_are_the_papers() -> None:
    assert tuple(SWEEP_RANGES) == PARAM_NAMES
    assert SWEEP_RANGES["w_dddl"] == ParamRange(3000.0, 50000.0)
    assert SWEEP_RANGES["a_min"] == ParamRange(-3.0, -2.5)
    assert SWEEP_RANGES["dl_max"] == ParamRange(0.4, 4.0)
    assert SWEEP_RANGES["w_v"].grid(5) == (10.0, 15.0, 20.0, 25.0, 30.0)
    # every range lies inside what construction accepts
    lows = StyleParams(**{k: r.low for k, r in SWEEP_RANGES.items()})
    highs = StyleParams(**{k: r.high for k, r in SWEEP_RANGES.items()})
    assert lows.w_dl == 5.0 and highs.w_dl == 20.0


def test_paper_table_is_verbatim() -> None:
    assert len(PAPER_TABLE) == 9
    assert PAPER_TABLE[(Style.AGGRESSIVE, Level.L1)].to_dict() == {
        "w_s": 0.6, "w_v": 30.0, "w_a": 0.3, "w_j": 0.2, "a_min": -3.0, "a_max": 3.0,
        "w_l": 3.0, "w_dl": 5.0, "w_ddl": 200.0, "w_dddl": 5000.0, "delta_adc": 0.5, "dl_max": 3.0,
    }  # fmt: skip
    assert PAPER_TABLE[("conservative", "L3")].w_dddl == 60000.0
    assert PAPER_TABLE[("normal", "L3")].w_dl == 12.0
    assert PAPER_TABLE[("normal", "L3")].dl_max == 1.6
    assert PAPER_TABLE.kpis("aggressive", "L1")["T_lc"] == pytest.approx(2.479)
    assert next(iter(PAPER_TABLE)) == (Style.AGGRESSIVE, Level.L1)
    assert list(PAPER_TABLE)[-1] == (Style.CONSERVATIVE, Level.L3)


@pytest.mark.parametrize("suffix", [".json", ".csv"])
def test_table_round_trip(tmp_path: Path, suffix: str) -> None:
    path = PAPER_TABLE.save(tmp_path / f"paper{suffix}")
    back = StyleTable.load(path)
    assert len(back) == 9
    for key in PAPER_TABLE:
        assert back[key] == PAPER_TABLE[key]
        assert back.kpis(*key) == pytest.approx(PAPER_TABLE.kpis(*key))


def test_csv_row_with_bad_value_names_row_and_field(tmp_path: Path) -> None:
    text = PAPER_TABLE.to_csv().splitlines()
    header = text[0].split(",")
    row = text[2].split(",")
    row[header.index("a_max")] = "-1.0"
    text[2] = ",".join(row)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(ParameterError) as info:
        StyleTable.load(path)
    assert str(info.value) == (
        f"{path} row 2: The 'a_max' parameter of StyleParams must be a float in the range [0.25, 15]. Got -1.0 instead."
    )


def test_json_table_with_unknown_style_is_rejected(tmp_path: Path) -> None:
    data = json.loads(PAPER_TABLE.to_json())
    data["rows"][0]["style"] = "sporty"
    path = tmp_path / "t.json"
    path.write_text(json.dumps(data))
    with pytest.raises(
        ParameterError, match=r"row 1: Unknown style 'sporty'; allowed: aggressive, normal, conservative."
    ):
        StyleTable.load(path)


def test_table_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="unsupported style-table format '.txt'"):
        StyleTable.load(tmp_path / "t.txt")
    (tmp_path / "t.json").write_text("{not json")
    with pytest.raises(ParameterError, match="not valid JSON"):
        StyleTable.load(tmp_path / "t.json")
    with pytest.raises(ParameterError, match="cannot read"):
        StyleTable.load(tmp_path / "missing.csv")
    (tmp_path / "cols.csv").write_text("style,level,w_s\naggressive,L1,0.6\n")
    with pytest.raises(ParameterError, match=r"missing column\(s\) w_v"):
        StyleTable.load(tmp_path / "cols.csv")


def test_missing_row_lists_what_the_table_has() -> None:
    table = StyleTable({(Style.NORMAL, Level.L2): NORMAL_L1}, name="one")
    with pytest.raises(ParameterError, match="Style table 'one' has no row aggressive L1; it has: normal L2."):
        table[(Style.AGGRESSIVE, Level.L1)]


def test_style_and_level_parsing() -> None:
    assert Style.parse("Aggressive") is Style.AGGRESSIVE
    assert Level.parse("l2") is Level.L2 and Level.parse(3) is Level.L3
    with pytest.raises(ParameterError, match="Unknown level 'L4'; allowed: L1, L2, L3."):
        Level.parse("L4")
