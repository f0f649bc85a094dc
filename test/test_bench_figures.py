"""make bench brings every benchmark's target figures together in one table."""

from neony_ros.bench import figures


def test_recorded_figures_come_out_as_one_table_in_measured_order(tmp_path, monkeypatch, capsys):
    path = tmp_path / 'figures.jsonl'
    monkeypatch.setenv(figures.FIGURES_ENV, str(path))
    figures.record('(b) / (a), elation', 1.91, '<= 1.5', False)
    figures.record('start-up before the first trial, median of 10', 2.4, '<= 2.5 s', True, 's')
    assert figures.main([str(path)]) == 0
    out = capsys.readouterr().out
    assert '(1 of 2 met)' in out
    lines = [line for line in out.splitlines() if line.startswith('| ') and 'figure' not in line]
    assert lines == ['| (b) / (a), elation | 1.91 | <= 1.5 | no |',
                     '| start-up before the first trial, median of 10 | 2.4 s | <= 2.5 s | yes |']


def test_without_the_variable_nothing_is_written_and_an_empty_file_is_one_sentence(
        tmp_path, monkeypatch, capsys):
    monkeypatch.delenv(figures.FIGURES_ENV, raising=False)
    figures.record('anything', 1.0, '>= 1', True)  # no file named: nothing to do
    assert list(tmp_path.iterdir()) == []
    assert figures.main([str(tmp_path / 'missing.jsonl')]) == 2
    (tmp_path / 'empty.jsonl').write_text('')
    assert figures.main([str(tmp_path / 'empty.jsonl')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith('error: ') for line in err)
