"""Figures, animations, report and slopes: files, content from data, and the HTML viewer in a
real headless Chromium."""

import json
import math
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

from cpgwalk import load_config, networks, simulate
from cpgwalk.analysis.stats import first_walker_generation, plateau_generation, run_statistics
from cpgwalk.cli import main
from cpgwalk.config import NEURONS
from cpgwalk.evolution.run import evolve
from cpgwalk.viz.animate import FPS, html_viewer
from cpgwalk.viz.gait import gait_figure
from cpgwalk.viz.network import network_figure

TINY = {"ga.population": 8, "ga.generations": 3, "evaluation.duration": 0.5}


def _not_blank(path, min_std=5.0):
    pixels = np.asarray(Image.open(path).convert("L"), dtype=float)
    return pixels.std() > min_std


def _pdf_opens(path, tmp_path):
    out = tmp_path / "page"
    subprocess.run(["pdftoppm", "-png", "-r", "40", "-f", "1", "-l", "1", str(path), str(out)], check=True,
                   capture_output=True)
    page = next(tmp_path.glob("page*.png"))
    return _not_blank(page, 1.0)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    base = tmp_path_factory.mktemp("runs")
    cfg = load_config(overrides=TINY)
    return [evolve(cfg, seed=s, out_dir=base / f"r{s}").out_dir for s in (1, 2)]


@pytest.fixture(scope="module")
def walk():
    cfg = load_config(preset="original", overrides={"evaluation.duration": 2.0})
    return cfg, simulate(networks.original_best(), cfg, record_every=10)


def test_plot_one_and_several_runs(runs, tmp_path, capsys):
    assert main(["plot", str(runs[0])]) == 0
    png, pdf = runs[0] / "evolution.png", runs[0] / "evolution.pdf"
    assert png.exists() and pdf.exists()
    width, height = Image.open(png).size
    assert 1000 < width < 2000 and 400 < height < 900
    assert _not_blank(png) and _pdf_opens(pdf, tmp_path)
    assert main(["plot", str(runs[0]), str(runs[1]), "--out", str(tmp_path / "both")]) == 0
    assert _not_blank(tmp_path / "both.png")
    assert main(["plot", str(tmp_path)]) == 2
    assert "no history.csv" in capsys.readouterr().err


def test_gait_figure_content_from_data(walk):
    cfg, r = walk
    interval = 0.055
    fig, drawn = gait_figure(r, cfg, interval)
    assert len(drawn.stick_rows) == math.floor(cfg.evaluation.duration / interval)
    # touchdowns counted independently from the recorded contact flags
    for side, marks in (("right", drawn.right_marks), ("left", drawn.left_marks)):
        c = r.data[f"contact_{side}"]
        onsets = int(np.count_nonzero((c[1:] == 1) & (c[:-1] == 0)))
        assert len(marks) == onsets > 0
    ax = fig.axes[0]
    mark_lines = [line for line in ax.lines if line.get_marker() == "|"]
    assert sorted(len(line.get_xdata()) for line in mark_lines) == sorted([len(drawn.right_marks),
                                                                           len(drawn.left_marks)])
    legs = [line for line in ax.lines if len(line.get_xdata()) == 3]
    assert len(legs) == 2 * len(drawn.stick_rows)


def test_network_heat_map_equals_decoded_w():
    net = networks.original_best()
    fig, W = network_figure(net, load_config())
    cells = np.asarray(fig.axes[1].images[0].get_array())
    assert np.array_equal(cells, W)
    # worked out from docs/model.md §5 by hand for the stored network
    assert cells[NEURONS.index("RH-F"), NEURONS.index("LH-F")] == -0.607
    assert cells[NEURONS.index("LK-E"), NEURONS.index("LH-F")] == -1.934
    assert cells[NEURONS.index("RH-E"), NEURONS.index("LH-E")] == -0.311
    assert np.count_nonzero(cells) == 16
    arrows = [t for t in fig.axes[0].texts if getattr(t, "arrow_patch", None) is not None]
    assert len(arrows) == 16


def test_gait_network_slopes_commands(tmp_path, capsys):
    stem = tmp_path / "g"
    assert main(["gait", "--preset", "original", "--duration", "1.0", "--out", str(stem)]) == 0
    for name in ("g.png", "g.pdf", "g-timeseries.png", "g-timeseries.pdf"):
        assert (tmp_path / name).exists()
    assert _not_blank(tmp_path / "g.png") and _not_blank(tmp_path / "g-timeseries.png")
    assert main(["network", "--network", "paper-table", "--out", str(tmp_path / "n")]) == 0
    assert _not_blank(tmp_path / "n.png") and _pdf_opens(tmp_path / "n.pdf", tmp_path)
    capsys.readouterr()
    assert main(["slopes", "--preset", "original", "--duration", "1.0", "--from", "-2", "--to", "2", "--step", "2",
                 "--out", str(tmp_path / "s")]) == 0
    table = capsys.readouterr().out
    assert len([line for line in table.splitlines() if line.strip().startswith(("-2.00", "0.00", "2.00"))]) == 3
    assert _not_blank(tmp_path / "s.png")
    assert main(["slopes", "--from", "3", "--to", "1"]) == 2


def test_gif_and_mp4_at_real_time(tmp_path):
    gif = tmp_path / "w.gif"
    assert main(["animate", "--preset", "original", "--duration", "1.0", "--out", str(gif)]) == 0
    img = Image.open(gif)
    assert img.n_frames == int(1.0 * FPS) + 1
    assert img.info["duration"] == 1000 // FPS
    assert _not_blank(gif)
    mp4 = tmp_path / "w.mp4"  # needs ffmpeg (installed by .ci/run)
    assert main(["animate", "--preset", "original", "--duration", "1.0", "--out", str(mp4)]) == 0
    assert mp4.read_bytes()[4:8] == b"ftyp"
    assert main(["animate", "--out", str(tmp_path / "w.avi")]) == 2


def test_mp4_without_ffmpeg_is_a_clear_error(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert main(["animate", "--preset", "original", "--duration", "0.2", "--out", str(tmp_path / "w.mp4")]) == 2
    assert "needs ffmpeg" in capsys.readouterr().err


def test_report(runs, capsys):
    assert main(["report", str(runs[0])]) == 0
    out = runs[0] / "report"
    page = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    assert page.count("data:image/png;base64,") == 5 and page.count("data:image/gif;base64,") == 1
    assert "http://" not in page and "https://" not in page and "src=\"/" not in page
    for text in ("Table 2", "step period", "human size", "plateau", "feedback paths off", "τ", "Gait analysis",
                 "stance slip", "slopes walked"):
        assert text in page and text in md
    for name in ("evolution.png", "gait.png", "network.png", "timeseries.png", "walk.gif", "analysis.png"):
        assert (out / name).exists() and name in md


def test_statistics_from_a_hand_made_history():
    rows = [
        {"generation": 0, "best_so_far": 0.3, "best_walker": 0.1, "fraction_fallen": 1.0, "feedback_off_walkers": 0},
        {"generation": 1, "best_so_far": 0.4, "best_walker": 0.2, "fraction_fallen": 0.99, "feedback_off_walkers": 2},
        {"generation": 2, "best_so_far": 2.0, "best_walker": 2.0, "fraction_fallen": 0.9, "feedback_off_walkers": 4},
        {"generation": 3, "best_so_far": 3.9, "best_walker": 3.9, "fraction_fallen": 0.5, "feedback_off_walkers": 1},
        {"generation": 4, "best_so_far": 4.0, "best_walker": 4.0, "fraction_fallen": 0.2, "feedback_off_walkers": 3},
    ]
    stats = run_statistics(rows)
    assert stats["first_walker_generation"] == 1          # first with fewer than 100 % fallen
    assert stats["first_walker_beyond_0.5m_generation"] == 2
    assert stats["plateau_generation"] == 3                # 3.9 >= 4.0 - 0.05 * 4.0
    assert stats["final_fraction_fallen"] == 0.2
    assert stats["mean_feedback_off_walkers"] == pytest.approx(2.0)
    assert first_walker_generation(rows[:1]) is None and plateau_generation([]) is None


def _chromium(tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                "--disable-background-networking", "--disable-component-update", "--disable-sync",
                "--window-size=1000,500", f"--user-data-dir={tmp_path / 'profile'}"):
        opts.add_argument(arg)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=opts)


@pytest.mark.browser
def test_html_viewer_in_headless_chromium(walk, tmp_path):
    from selenium.webdriver.common.by import By
    cfg, r = walk
    page = tmp_path / "walk.html"
    page.write_text(html_viewer(r, cfg, "stored network"))
    n_frames = int(cfg.evaluation.duration * FPS) + 1
    driver = _chromium(tmp_path)
    try:
        driver.get(page.as_uri())
        assert driver.find_element(By.ID, "frame").text == f"frame 1 / {n_frames}"
        assert driver.find_element(By.ID, "slider").get_attribute("max") == str(n_frames - 1)
        assert driver.find_element(By.ID, "time").text == "t = 0.000 s"
        driver.find_element(By.ID, "play").click()
        time.sleep(0.8)
        t_shown = float(driver.find_element(By.ID, "time").text.split()[2])
        assert t_shown > 0.1
        errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
        requests = [json.loads(e["message"])["message"] for e in driver.get_log("performance")]
        urls = {m["params"]["request"]["url"] for m in requests if m["method"] == "Network.requestWillBeSent"}
        # the browser's own start page (chrome://, about:) is not the viewer's doing; data: URLs use no network
        internal = ("chrome:", "chrome-untrusted:", "about:", "devtools:", "data:")
        fetched = {u for u in urls if not u.startswith(internal)}
        assert fetched <= {page.as_uri()}, fetched
        shot = tmp_path / "shot.png"
        shot.write_bytes(driver.get_screenshot_as_png())
        assert _not_blank(shot)
    finally:
        driver.quit()


def test_core_does_not_import_plotting():
    code = ("import sys, cpgwalk; from cpgwalk.evolution.run import evolve; import cpgwalk.cli; "
            "cfg = cpgwalk.load_config(overrides={'evaluation.duration': 0.01}); "
            "cpgwalk.simulate(cpgwalk.networks.original_best(), cfg); "
            "bad = [m for m in ('matplotlib', 'PIL', 'selenium') if m in sys.modules]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)
