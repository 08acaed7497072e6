"""Monte Carlo campaigns (``pptc montecarlo NAME``): dispersed spacecraft, robustness statistics, resumable.

A campaign draws N true spacecraft around the nominal one of an attitude scenario (``slew``,
``slew3d``, ``track``), runs each closed loop, and tells what fraction keep the funnel and the
precision, and which parameters break it. ``docs/montecarlo.md`` has the whole story:

* :mod:`.config` -- :class:`MonteCarloConfig`: the base scenario, the dispersions, the pass criteria;
* :mod:`.sampling` -- :func:`draw_sample`: sample i of seed S from ``SeedSequence(S, spawn_key=(i, group))``;
* :mod:`.batch` -- :func:`run_sample_batch`: many samples in one batch of the attitude loop, one row each;
* :mod:`.executors` -- sequential, ``concurrent.futures`` processes, Dask: the same batch function;
* :mod:`.folder` -- :func:`run_campaign`: config.toml, the append-only samples.jsonl, summary.json, worst/;
* :mod:`.statistics` -- pass rates with a 95 % lower bound, percentiles, the worst samples, the table.

What a dispersion changes is the TRUE spacecraft; the controller keeps the nominal locked inertia
J0 = J_locked,nominal · diag(uncertainty.inertia_scale).
"""

from scenarios.campaign.batch import DEFAULT_BATCH, rerun_sample, run_sample_batch
from scenarios.campaign.config import (
    CAMPAIGN_TYPES,
    PASS_CRITERIA,
    CampaignError,
    DispersionConfig,
    MonteCarloConfig,
    campaign_header,
    resolve_campaign,
    write_campaign_file,
)
from scenarios.campaign.folder import (
    ROWS_FILE,
    check_campaign,
    check_folder,
    read_rows,
    record_sample,
    run_campaign,
)
from scenarios.campaign.sampling import Sample, draw_sample, nominal_spacecraft
from scenarios.campaign.statistics import summarize, summary_table

__all__ = [
    "CAMPAIGN_TYPES",
    "DEFAULT_BATCH",
    "PASS_CRITERIA",
    "ROWS_FILE",
    "CampaignError",
    "DispersionConfig",
    "MonteCarloConfig",
    "Sample",
    "campaign_header",
    "check_campaign",
    "check_folder",
    "draw_sample",
    "nominal_spacecraft",
    "read_rows",
    "record_sample",
    "rerun_sample",
    "resolve_campaign",
    "run_campaign",
    "run_sample_batch",
    "summarize",
    "summary_table",
    "write_campaign_file",
]
