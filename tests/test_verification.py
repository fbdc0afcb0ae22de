"""Every number the paper quotes for limestone, as one test case each (the same checks that
`adhesio verify` and `adhesio figures` write into verification.md/.json)."""
import json

import pytest

from adhesio import limestone
from adhesio import verification as V

# Item 19 (delta_C,H < 0.06 nm) with the printed G* in the tangential law is a known discrepancy
# of the paper (reading R6b): it is expected to fail -- strictly, so that a change that made it
# pass (or a fake pass) is noticed.  Its G variant (19G) must pass.
KNOWN = {"19": "R6b: with the printed G*, delta_C,H reaches ~0.092 nm at r_K = 14 nm"}


@pytest.mark.parametrize("check_id", [
    pytest.param(k, marks=pytest.mark.xfail(reason=KNOWN[k], strict=True)) if k in KNOWN else k
    for k in V.CHECKS])
def test_quoted_number(check_id):
    c = V.run_check(check_id)
    assert c.passed, f"{c.id}: quoted {c.quoted}; adhesio {c.computed}"


def test_known_failure_is_labelled_not_hidden():
    c = V.run_check("19")
    assert not c.passed and c.known and "R6b" in c.known
    assert c.values["delta_C_14nm"] == pytest.approx(0.092e-9, rel=0.01)
    assert c.values["delta_0_14nm"] == pytest.approx(0.0613e-9, rel=0.01)   # Eq. 27, ~ the caption's bound
    g = V.run_check("19G")
    assert g.passed and not g.known and g.values["delta_C_14nm"] < 0.06e-9


def test_checks_fail_for_a_wrong_material():
    # the same checks on a different material must not pass (they can fail)
    other = limestone().with_(E=100e9)
    failed = [c.id for c in V.run_checks(other) if not c.passed]
    assert {"6", "16", "22", "26", "27", "G*"} <= set(failed), failed


def test_verification_files(tmp_path):
    checks = V.run_checks()
    md, js = V.write_verification(tmp_path, checks)
    doc = json.loads(js.read_text())
    assert [c["id"] for c in doc["checks"]] == list(V.CHECKS)
    by_id = {c["id"]: c for c in doc["checks"]}
    assert by_id["19"]["status"] == "fail (known)" and by_id["19G"]["status"] == "pass"
    assert all(c["status"] == "pass" for k, c in by_id.items() if k != "19")
    assert doc["all_pass_or_known"] is True
    for c in doc["checks"]:
        assert c["quoted"] and c["computed"] and c["assumption"]
    text = md.read_text()
    assert "| 19 |" in text and "FAIL** (known)" in text and "r_K = 6-14 nm" in text
    assert text.count("**pass**") == len(checks) - 1
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
