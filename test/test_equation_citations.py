"""Citations of the paper's equations use its compiled numbers (docs/model.md, Equation numbers).

The paper numbers every display from 1 to 39 in order. Its LaTeX labels (eq2, eq3, eq5, eq22, ...)
and some earlier counts in this repository did not match; these tests catch a citation outside
1..39, a citation next to an unambiguous keyword (planner, finger loop, contact force, ...) that
points into another part of the paper, and a table of equations whose rows leave their section.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MODEL_DOC = ROOT / "docs" / "model.md"
LAST_EQUATION = 39

# The parts of the paper, as compiled. docs/model.md's table must agree (tested below).
PARTS = {
    "arm": range(1, 9),
    "slider input": range(9, 13),
    "gripper-input lift h": range(13, 16),
    "cross-section": range(16, 20),
    "finger loops": range(20, 27),
    "planner": range(27, 30),
    "contact points": range(30, 32),
    "contact forces": range(32, 37),
    "spring torques": range(37, 38),
    "objective": range(38, 40),
}

# Keywords (regular expressions, matched as whole words in lower case with "_" and "-" read as
# spaces) that name one part without doubt, and the equations a citation next to them may use.
KEYWORDS = {
    "planner": PARTS["planner"],
    "x veh": PARTS["planner"],
    "y veh": PARTS["planner"],
    "target vehicle": PARTS["planner"],
    "finger loops?": PARTS["finger loops"],
    "loops of one finger": PARTS["finger loops"],
    "loop 1": range(20, 23),
    "loop 2": range(23, 26),
    "triangle": range(26, 27),
    "l25": range(26, 27),
    "slider input": range(9, 16),
    "gripper input": range(9, 20),
    "cross section": PARTS["cross-section"],
    "contact forces?": PARTS["contact forces"],
    "spring torques?": PARTS["spring torques"],
    "spring law": PARTS["spring torques"],
}
# How far before a citation a keyword counts, in characters of whitespace-collapsed text.
WINDOW = 60

# Section headings of docs/*.md whose tables have an "Eq." column, and the part they describe.
TABLE_SECTIONS = {
    "Arm": PARTS["arm"],
    "Slider input": range(9, 16),
    "Finger loops": PARTS["finger loops"],
}

CITATION = re.compile(
    r"(?i:\bEqs?\.)[\s~]*(?P<numbers>\d+(?:\s*(?:[-\u2013]|,|and)\s*\d+)*)"
    # test names such as test_printed_eq5_... (a LaTeX label like eq22 is not a citation)
    r"|(?<=_)eq_?(?P<identifier>\d+)"
)


def _sources():
    """Docs and source files that may cite the paper (this file's examples excluded)."""
    patterns = ("umlm_ros/**/*.py", "test/**/*.py", "bench/**/*.py", "design/**/*.py",
                "docs/*.md", "config/*.yaml", "README.md")
    files = sorted({path for pattern in patterns for path in ROOT.glob(pattern)})
    return [path for path in files if path.resolve() != Path(__file__).resolve()]


def _numbers(text):
    """Equation numbers of one citation: "20-26" gives 20..26, "4 and 7" gives 4, 7."""
    numbers = []
    for part in re.split(r"\s*(?:,|and)\s*", text.strip()):
        ends = [int(value) for value in re.split(r"\s*[-\u2013]\s*", part) if value]
        numbers.extend(range(ends[0], ends[-1] + 1) if len(ends) == 2 else ends)
    return numbers


def _normalise(text):
    return re.sub(r"\s+", " ", re.sub(r"[_\-]", " ", text)).lower()


def citations(text):
    """Yield (numbers, window) for every citation in a text.

    The window is the text just before the citation, at most WINDOW characters once whitespace
    is collapsed, and not reaching back past the previous citation or a table cell border.
    """
    previous_end = 0
    for match in CITATION.finditer(text):
        raw = match.group("numbers") or match.group("identifier")
        before = text[previous_end:match.start()].rsplit("|", 1)[-1]
        window = _normalise(before)[-WINDOW:]
        if match.group("identifier"):
            # a name such as test_distal_triangle_obeys_eq_26: the name itself is the context
            name = re.findall(r"[A-Za-z_]*$", text[:match.start()])[0]
            window = _normalise(name)
        previous_end = match.end()
        yield _numbers(raw), window


def check_citation(numbers, window):
    """Return why a citation is wrong, or None."""
    outside = [n for n in numbers if not 1 <= n <= LAST_EQUATION]
    if outside:
        return f"Eq. {outside} is outside 1..{LAST_EQUATION}"
    found = [word for word in KEYWORDS if re.search(rf"\b{word}\b", window)]
    if found:
        allowed = set().union(*(KEYWORDS[word] for word in found))
        wrong = [n for n in numbers if n not in allowed]
        if wrong:
            return f"Eq. {wrong} after {found!r} should be in {sorted(allowed)}"
    return None


def _markdown_tables(text):
    """Yield (section heading, rows as lists of cells) for every table with an "Eq." column."""
    heading = ""
    lines = text.splitlines()
    index = 0
    while index < len(lines):
        line = lines[index]
        if line.startswith("#"):
            heading = line.lstrip("#").strip()
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if line.startswith("|") and cells[0] == "Eq.":
            rows = []
            index += 2  # the header and its |---| line
            while index < len(lines) and lines[index].startswith("|"):
                rows.append([cell.strip() for cell in lines[index].strip().strip("|").split("|")])
                index += 1
            yield heading, rows
            continue
        index += 1


def _leading_numbers(cell):
    match = re.match(r"(\d+)(?:\s*[-\u2013]\s*(\d+))?", cell)
    if match is None:
        return []  # "—": not in the paper
    return _numbers(match.group(0))


# ---------------------------------------------------------------------------- the checker


@pytest.mark.parametrize("text", [
    'class VehicleMounting:\n    """Offsets of the arm on its vehicle in the planner\'s Eq. 20',
    "as on the paper's target vehicle (y_veh, Eq. 20)",
    "  finger closes as the alphas grow. Loop 1 (Eq. 19): input link l16",
    "link l21 at the PIP joint, proximal phalanx l18. Loop 2\n    (Eq. 21): l21, coupler l24",
    "Third side l25 of the distal triangle, m (Eq. 23 solved for l25).",
    "| 5 | the contact forces (Eq. 24) |",
    "see Eq. 40",
    "def test_distal_triangle_obeys_eq_23(finger):",
])
def test_checker_rejects_a_wrong_citation(text):
    problems = [check_citation(*cited) for cited in citations(text)]
    assert problems and all(problems), text


@pytest.mark.parametrize("text", [
    "Offsets of the arm on its vehicle in the planner's Eqs. 27-29, m.",
    "as on the paper's target vehicle (y_veh, Eq. 27)",
    "Loop 1 (Eq. 20): input link l16 ... Loop 2\n    (Eq. 23): l21, coupler l24",
    "Gripper kinematics: slider input, cross-section and finger loops (Eqs. 9-26).",
    "the ratios come from Eq. 4, Eq. 7 and the gripper input",
    "def test_distal_triangle_obeys_eq_26(finger):",
])
def test_checker_accepts_a_right_citation(text):
    found = list(citations(text))
    assert found
    assert [check_citation(*cited) for cited in found] == [None] * len(found)


def test_citation_numbers_are_parsed_with_ranges_and_lists():
    text = "Eqs. 20\u201322, Eq. 4 and 7, Eqs. 20-21, 23-24; test_obeys_eq_26; label eq22"
    assert [numbers for numbers, _ in citations(text)] == [
        [20, 21, 22], [4, 7], [20, 21, 23, 24], [26]
    ]


# ----------------------------------------------------------------------- the repository


def test_every_citation_in_the_repository_uses_the_compiled_numbers():
    problems = []
    count = 0
    for path in _sources():
        for numbers, window in citations(path.read_text()):
            count += 1
            problem = check_citation(numbers, window)
            if problem:
                problems.append(f"{path.relative_to(ROOT)}: {problem} (... {window!r})")
    assert count > 50  # the scan does find the citations
    assert not problems, "\n".join(problems)


def test_equation_tables_stay_in_their_section():
    checked = 0
    for path in sorted((ROOT / "docs").glob("*.md")):
        for heading, rows in _markdown_tables(path.read_text()):
            allowed = next((part for name, part in TABLE_SECTIONS.items()
                            if heading.startswith(name)), range(1, LAST_EQUATION + 1))
            for row in rows:
                numbers = _leading_numbers(row[0])
                checked += bool(numbers)
                wrong = [n for n in numbers if n not in allowed]
                assert not wrong, f"{path.name}, {heading!r}: row {row[0]!r} outside {allowed}"
    assert checked > 20


def test_model_doc_numbers_every_display_once_in_the_papers_parts():
    tables = dict(_markdown_tables(MODEL_DOC.read_text()))
    rows = tables["Equation numbers"]
    assert [int(row[0]) for row in rows] == list(range(1, LAST_EQUATION + 1))
    parts = {}
    for row in rows:
        parts.setdefault(row[2], []).append(int(row[0]))
    assert {name: list(numbers) for name, numbers in PARTS.items()} == parts
