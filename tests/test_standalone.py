"""The repository stands alone: nothing in it points at material outside the repository."""
import re
import subprocess

from study.paths import PROJ_ROOT


def test_no_path_outside_the_repository():
    files = subprocess.run(["git", "ls-files"], cwd=PROJ_ROOT, capture_output=True, text=True, check=True).stdout.split()
    pattern = re.compile(r"\.\./shared|shared/notes|shared/seed|shared notes")
    offenders = []
    for name in files:
        path = PROJ_ROOT / name
        if path.suffix not in {".py", ".md", ".csv", ".toml", ".txt", ""} or not path.is_file():
            continue
        for k, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            if pattern.search(line) and name != "tests/test_standalone.py":
                offenders.append(f"{name}:{k}")
    assert not offenders, f"references to material outside the repository: {offenders}"


def test_readme_cites_the_paper_by_doi():
    assert "10.1016/j.robot.2015.06.006" in (PROJ_ROOT / "README.md").read_text(encoding="utf-8")
