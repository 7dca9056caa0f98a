"""Reporting: what a grid of runs shows (RESULTS.md, the figures), from the files a run leaves
behind and nothing else.

The reporting layer sits above the training side (`gvdn.experiments`) and the benchmark
(`gvdn.benchmark`), whose files and names it reads; nothing below imports it (`gvdn.cli` does).
The report's parts, one job per module, each reading only the one before it:

* `conditions` — which perception and features a run saw (its config.toml), and the folder name
  that condition gets in a results tree;
* `runs` — loading run directories (a grid, a results tree with or without condition folders) and
  the grid's ``reproduce.json`` invocations;
* `curves` — per-run summaries of a metric curve: final value, area under it, smoothing;
* `stats` — across seeds: means with Student-t intervals, Welch intervals of differences and
  the symmetric verdict, all with quantiles from `scipy.stats`;
* `claims` — the paper's five claims (a)–(e) checked with `stats`;
* `dialogs` — what the dialogs did: wrong rooms named, the learned policy against the script;
* `dialog_tables` and `markdown` — the tables and the whole RESULTS.md text.

Around them: `plots` (every figure), `report` (figures and RESULTS.md of a set of runs, for
`gvdn plot` and `gvdn reproduce`), `cross_house_report` (the cross-house experiment's
RESULTS.md) and `evidence` (publishing a results tree and checking it against its evidence).
"""
