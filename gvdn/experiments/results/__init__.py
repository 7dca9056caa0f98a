"""The report of a grid of runs (RESULTS.md), from the files a run leaves behind and nothing else.

One job per module, each reading only the one before it:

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
"""
