"""make bench's estimate of make paper: its runs counted from the Makefile, priced by kind."""

from collections import Counter
import json

from neony_ros.bench import figures, paper_estimate as pe


def test_make_papers_runs_are_counted_from_the_makefile_by_set_and_kind():
    sets = pe.launch_sets(pe.make_commands('paper'))
    assert [(pe.set_name(args), len(specs)) for _, args, specs in sets] == [
        ('robot no_elation,dynamic,elation, 10 seeds, --jobs 2', 30),
        ('robot elation from 40, 10 seeds, --jobs 2', 10),
        ('infant 4 groups, 10 seeds, --jobs 2', 40),
        ('robot elation,no_elation, grid 3x2, 5 seeds, --jobs 2', 60),
        ('infant 4 groups, grid 3x3, 5 seeds, --jobs 2', 180)]
    kinds = Counter(pe.kind_of(s) for _, _, specs in sets for s in specs)
    assert sum(n for k, n in kinds.items() if k[0] == 'robot') == 100
    assert sum(n for k, n in kinds.items() if k[0] == 'infant') == 220
    assert kinds['robot', 'elation', 100, 40] == 10  # elation from epoch 40: a kind of its own
    assert all(s.compose for _, _, specs in sets for s in specs)  # priced as make paper runs them


def test_a_pool_starts_each_run_on_the_first_free_slot_slowed_by_sharing():
    assert pe.pool_s([10, 10, 10, 10], jobs=2, speedup=2.0) == 20.0
    assert pe.pool_s([10, 10, 10, 10], jobs=2, speedup=1.6) == 25.0  # each 10 / 0.8
    assert pe.pool_s([100, 1, 1], jobs=2, speedup=2.0) == 100.0  # the longest run's tail
    assert pe.pool_s([3, 4], jobs=1, speedup=1.0) == 7.0


def test_the_speed_up_is_the_composed_one_this_bench_recorded_last(tmp_path, monkeypatch):
    monkeypatch.setenv(figures.FIGURES_ENV, str(tmp_path / 'figures.jsonl'))
    assert pe.figures_speedup() is None
    figures.record('--jobs 2 / --jobs 1 (speed-up)', 1.4, '>= 1.8', False)
    figures.record(f'{pe.SPEEDUP_FIGURE}', 1.5, '>= 1.8', False)
    figures.record(f"{pe.SPEEDUP_FIGURE}, 30 epochs (make run's size)", 1.7, '>= 1.8', False)
    assert pe.figures_speedup() == 1.7


def test_the_estimate_prices_every_set_prints_the_floor_and_records_one_figure(
        tmp_path, monkeypatch, capsys):
    measured = []

    def measure_kind(kind, compose, seeds, out):  # a run of each kind, as if measured
        measured.append(kind)
        return (100.0 if kind[0] == 'robot' else 5.0), 20_000, 1.0, []

    monkeypatch.setattr(pe, 'measure_kind', measure_kind)
    monkeypatch.setattr(pe, 'report_s_per_folder', lambda folders, out: 0.6)
    monkeypatch.setattr(pe.timings, 'step_price_s', lambda: 50e-6)
    monkeypatch.setenv(figures.FIGURES_ENV, str(tmp_path / 'figures.jsonl'))
    assert pe.main(['--speedup', '2']) == 0
    out = capsys.readouterr().out
    assert len(measured) == len(set(measured)) == 8  # 4 robot kinds, 4 infant groups: once each
    # 100 robot runs of 100 s and 220 infant runs of 5 s on 2 slots at a speed-up of 2
    # (5550 s), 1 s of launcher for each of the 5 sets, 0.6 s of report per run folder (192 s)
    assert '5747 = 95.8 min (target <= 45 min)' in out
    # the floor: 320 runs of 20,000 steps at 50 us, on 2 cores
    assert 'the same steps): 320 run-s, 2.7 min on 2 cores' in out
    assert pe.figures_speedup() is None  # given on the command line, not recorded
    row = [json.loads(line) for line in (tmp_path / 'figures.jsonl').read_text().splitlines()]
    assert [(r['figure'], round(r['value'], 1), r['met']) for r in row] == [
        ('make paper, estimated', 95.8, False)]
