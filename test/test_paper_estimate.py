"""make bench's estimate of make paper: its runs counted from the Makefile, priced by kind."""

from collections import Counter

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
