"""step-view: the page over a real recorded run, driven in headless Chromium through selenium.

A recorded run of two short episodes on the real simulator (recipes/full.yaml on a small custom
split) is turned into the static page, opened from disk, and used as a person would: the episode
list, its filters, a click on an episode, the view and map images, the arrow keys. A toy run
without recordings checks that the page says so and shows the results. The browser tests skip
only where Debian's chromium and chromium-driver are not installed (scripts/setup.sh installs them).
"""

from __future__ import annotations

import io
import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from step_framework.runner import run_file
from step_framework.viewer.cli import main as step_view
from step_framework.viewer.load import failure_mode, outcome

ROOT = Path(__file__).resolve().parents[2]
FULL = ROOT / "recipes" / "full.yaml"
SMALL_RECORDED_SPLIT = [
    "environment.params.split=custom",
    "environment.params.seed_start=4242",
    "environment.params.episodes=2",
    "environment.params.rooms_max=2",
    "environment.params.task_types=[objectnav, pick_and_place_simple]",
    "run.episodes=2",
    "run.max_steps=200",
    "run.record=true",
]
PROJECT_SCRIPTS = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")


def _view(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    code = step_view([*args], out=out, err=err)
    return code, out.getvalue(), err.getvalue()


# --------------------------------------------------------------------------- without a browser


def test_not_a_run_folder_is_a_user_error(tmp_path):
    code, _, err = _view(str(tmp_path))
    assert code == 2 and str(tmp_path) in err and "not a run folder" in err and "Traceback" not in err
    missing = tmp_path / "nope"
    code, _, err = _view(str(missing))
    assert code == 2 and str(missing) in err and "does not exist" in err


def test_the_command_exits_2_naming_the_path(tmp_path):
    (tmp_path / "notes.txt").write_text("not a run")
    target = tmp_path / "notes.txt"
    proc = subprocess.run([sys.executable, "-m", "step_framework.viewer.cli", str(target)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and str(target) in proc.stderr and "Traceback" not in proc.stderr
    assert PROJECT_SCRIPTS["step-view"] == "step_framework.viewer.cli:main"


def test_outcome_and_failure_mode_from_a_result():
    assert outcome(None) == "unfinished" and failure_mode(None) == "unfinished"
    ok = {"success": True, "stop_reason": "stop"}
    assert outcome(ok) == "success" and failure_mode(ok) == ""
    failed = {"success": False, "stop_reason": "max_failed_actions", "conditions_met": 1}
    assert outcome(failed) == "fail" and failure_mode(failed) == "max_failed_actions, partial"
    raised = {"success": False, "stop_reason": "error", "error": "Traceback ...\n  x\nValueError: bad scene\n"}
    assert outcome(raised) == "error" and failure_mode(raised) == "error: ValueError"
    labelled = {"success": False, "stop_reason": "stop", "extra": {"failure_mode": "object search failure"}}
    assert failure_mode(labelled) == "object search failure"


# --------------------------------------------------------------------------- runs


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("recorded")
    out = tmp / "run"
    run_file(FULL, [*SMALL_RECORDED_SPLIT, f"environment.params.episodes_dir={tmp / 'cache'}", f"run.out_dir={out}"],
             show_progress=False)
    return out


@pytest.fixture
def unrecorded_run(toy_recipe, tmp_path) -> Path:
    run_file(toy_recipe(env_params="{episodes: 3}"), show_progress=False)
    return tmp_path / "runs" / "toy"


def _results(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "results.jsonl").read_text().splitlines()]


def test_site_holds_the_recorded_decisions(recorded_run, tmp_path):
    code, out, _ = _view(str(recorded_run), "--out", str(tmp_path / "site"))
    assert code == 0 and "2 recorded" in out
    page = (tmp_path / "site" / "index.html").read_text(encoding="utf-8")
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "") and "https://" not in page  # no network
    for result in _results(recorded_run):
        assert result["episode_id"] in page


# --------------------------------------------------------------------------- in the browser


@pytest.fixture(scope="module")
def browser():
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        pytest.skip(f"needs Debian's chromium and chromium-driver ({CHROMIUM}, {CHROMEDRIVER}): run scripts/setup.sh")
    from selenium import webdriver  # a dev dependency (pip install -e '.[dev]')
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1500,950"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(executable_path=str(CHROMEDRIVER)), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


def _rows(driver):
    from selenium.webdriver.common.by import By

    return driver.find_elements(By.CSS_SELECTOR, "#episodes tr.episode")


def _visible_ids(driver) -> list[str]:
    return [r.get_attribute("data-id") for r in _rows(driver) if r.is_displayed()]


def _wait(driver, condition, what: str):
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, 20, poll_frequency=0.1).until(lambda d: condition(d), message=what)


def _loaded(driver, image_id: str) -> bool:
    return driver.execute_script(
        "var i = document.getElementById(arguments[0]); return i.complete && i.naturalWidth > 0;", image_id
    )


def test_browser_lists_filters_and_steps_through_decisions(browser, recorded_run, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import Select

    assert _view(str(recorded_run))[0] == 0  # the default place: RUN_FOLDER/viewer/index.html
    results = _results(recorded_run)
    ids = [r["episode_id"] for r in results]
    browser.get((recorded_run / "viewer" / "index.html").resolve().as_uri())
    assert _visible_ids(browser) == ids
    assert browser.find_element(By.ID, "notice").is_displayed() is False

    # filters: the text box and the task-type select hide rows; clearing shows them again
    box = browser.find_element(By.ID, "filter-text")

    def type_in(text: str) -> None:  # as a person edits the box (each key is an input event)
        box.send_keys(Keys.CONTROL, "a")
        box.send_keys(Keys.BACKSPACE)
        box.send_keys(text)

    type_in(ids[1])
    assert _visible_ids(browser) == [ids[1]]
    type_in("no such episode")
    assert _visible_ids(browser) == []
    assert "0 of 2" in browser.find_element(By.ID, "shown-count").text
    type_in("")
    assert _visible_ids(browser) == ids
    Select(browser.find_element(By.ID, "filter-task")).select_by_value(results[0]["task_type"])
    assert _visible_ids(browser) == [ids[0]]
    Select(browser.find_element(By.ID, "filter-task")).select_by_value("")
    outcomes = {("success" if r["success"] else "fail") for r in results}
    select = Select(browser.find_element(By.ID, "filter-outcome"))
    assert {o.get_attribute("value") for o in select.options} == {"", *outcomes}
    first = sorted(outcomes)[0]
    select.select_by_value(first)
    assert set(_visible_ids(browser)) == {r["episode_id"] for r in results if ("success" if r["success"] else "fail") == first}
    select.select_by_value("")

    # an episode: its first decision, with both images loaded and the pose drawn on the map
    episode = ids[1]
    lines = [json.loads(x) for x in (recorded_run / "episodes" / episode / "decisions.jsonl").read_text().splitlines()]
    assert len(lines) >= 3
    next(r for r in _rows(browser) if r.get_attribute("data-id") == episode).click()
    index = browser.find_element(By.ID, "decision-index")
    assert index.get_attribute("data-index") == "0"
    _wait(browser, lambda d: _loaded(d, "view-img") and _loaded(d, "map-img"), "view and map images load")
    assert browser.find_element(By.ID, "view-img").get_attribute("src").endswith(lines[0]["images"]["view"])
    assert browser.find_element(By.ID, "map-img").get_attribute("src").endswith(lines[0]["images"]["map"])
    pose = browser.find_element(By.ID, "pose-marker")
    assert float(pose.get_attribute("cx")) == pytest.approx(lines[0]["map_pose"]["pixel"][0])
    assert float(pose.get_attribute("cy")) == pytest.approx(lines[0]["map_pose"]["pixel"][1])
    assert browser.find_element(By.ID, "decision").text.startswith(lines[0]["decision"])
    assert browser.find_element(By.ID, "reasoning").text.strip() == lines[0]["reasoning"].strip()

    # the arrow keys move between decisions, and the images follow
    body = browser.find_element(By.TAG_NAME, "body")
    body.send_keys(Keys.ARROW_RIGHT)
    body.send_keys(Keys.ARROW_RIGHT)
    assert index.get_attribute("data-index") == "2"
    _wait(browser, lambda d: _loaded(d, "view-img") and _loaded(d, "map-img"), "the third decision's images load")
    assert browser.find_element(By.ID, "view-img").get_attribute("src").endswith(lines[2]["images"]["view"])
    assert browser.find_element(By.ID, "map-img").get_attribute("src").endswith(lines[2]["images"]["map"])
    assert browser.find_element(By.ID, "decision").text.startswith(lines[2]["decision"])
    body.send_keys(Keys.ARROW_LEFT)
    assert index.get_attribute("data-index") == "1"
    assert browser.find_element(By.ID, "view-img").get_attribute("src").endswith(lines[1]["images"]["view"])
    browser.find_element(By.ID, "prev").click()
    assert index.get_attribute("data-index") == "0"
    body.send_keys(Keys.ARROW_LEFT)  # stays at the first
    assert index.get_attribute("data-index") == "0"
    body.send_keys(Keys.END)
    assert index.get_attribute("data-index") == str(len(lines) - 1)
    body.send_keys(Keys.ARROW_LEFT)
    _wait(browser, lambda d: _loaded(d, "view-img") and _loaded(d, "map-img"), "images load")

    shot = tmp_path / "viewer.png"
    assert browser.save_screenshot(str(shot))
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 20_000


def test_browser_shows_results_of_an_unrecorded_run(browser, unrecorded_run):
    from selenium.webdriver.common.by import By

    assert _view(str(unrecorded_run))[0] == 0
    browser.get((unrecorded_run / "viewer" / "index.html").resolve().as_uri())
    notice = browser.find_element(By.ID, "notice")
    assert notice.is_displayed() and "No recordings" in notice.text
    ids = [r["episode_id"] for r in _results(unrecorded_run)]
    assert _visible_ids(browser) == ids
    _rows(browser)[0].click()
    assert browser.find_element(By.ID, "no-recording").is_displayed()
    assert not browser.find_element(By.ID, "steps").is_displayed()
    table = browser.find_element(By.ID, "result-table").text
    assert "planner_calls" in table and "stop_reason" in table


def test_site_moved_with_the_run_folder_still_finds_its_images(browser, recorded_run, tmp_path):
    """Images are linked relative to the page, so the run folder (with its viewer/) can be moved."""
    assert _view(str(recorded_run))[0] == 0
    moved = tmp_path / "moved"
    shutil.copytree(recorded_run, moved)
    browser.get((moved / "viewer" / "index.html").resolve().as_uri() + "#" + _results(moved)[0]["episode_id"] + "/1")
    _wait(browser, lambda d: _loaded(d, "view-img") and _loaded(d, "map-img"), "images load from the moved folder")
    src = browser.execute_script("return document.getElementById('view-img').src;")
    assert "/moved/episodes/" in src


def test_browser_hides_the_map_of_a_run_without_one(browser, toy_recipe, tmp_path):
    """The toy world has no map renderer: its decisions show the view and no empty map."""
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    run_file(toy_recipe(env_params="{episodes: 1}", run="record: true"), show_progress=False)
    run_dir = tmp_path / "runs" / "toy"
    assert _view(str(run_dir))[0] == 0
    browser.get((run_dir / "viewer" / "index.html").resolve().as_uri())
    _rows(browser)[0].click()
    _wait(browser, lambda d: _loaded(d, "view-img"), "the view loads")
    assert not browser.find_element(By.ID, "map-figure").is_displayed()
    assert browser.execute_script("return document.getElementById('map-img').hasAttribute('src');") is False
    browser.find_element(By.TAG_NAME, "body").send_keys(Keys.ARROW_RIGHT)
    assert browser.find_element(By.ID, "decision-index").get_attribute("data-index") == "1"


def test_page_data_cannot_break_out_of_its_script(tmp_path):
    from step_framework.viewer.site import write_site

    nasty = "</script><script>alert(1)</script> {{script}} <!--"
    run = {"run_dir": str(tmp_path), "name": nasty, "description": "", "record": True, "metrics": {},
           "recorded_episodes": 0,
           "episodes": [{"episode_id": "e1", "task_type": "t", "instruction": nasty, "scene_id": "", "outcome": "fail",
                         "failure_mode": nasty, "result": {"episode_id": "e1"}, "recorded": False, "decisions": []}]}
    page = write_site(run, tmp_path / "site").read_text(encoding="utf-8")
    data = page.split('<script type="application/json" id="run-data">', 1)[1].split("</script>", 1)[0]
    assert json.loads(data)["episodes"][0]["instruction"] == nasty
    assert page.count("<script") == 2 and "<script>alert(1)" not in page
    assert "&lt;/script&gt;" in page.split("</title>")[0]  # the title is escaped
