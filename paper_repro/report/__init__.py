"""Report step: reads only the run folders, writes results (CSV/JSON/PNG) and REPRODUCTION.md.

    python -m paper_repro.report [--runs DIR] [--variant reference paper quick ...]
                                 [--results DIR] [--markdown FILE]

Definitions (written into REPRODUCTION.md too):
- trials to success: the first controlled trial whose real cost stays below 0.1 over its last
  10 steps (aepilco_sym.learning.SuccessRule); a run that never succeeds counts as
  budget + 1 in medians and paired tests ("> budget" when the median lands there).
- convergent trial: that first successful trial; Table 6's distance is the Euclidean norm of
  (predicted E[c_t] - real c_t) over its steps, as the paper.
- Table 8: total wall time up to and including the convergent trial, and mean per trial.
- Figure 3: mean real cost of the last 16/30/20/70 steps per trial, averaged over seeds
  (bold, over the trials every run reached) and per run (thin).
- complete run: all trials done, or (systems other than the cart pole) the 3 trials after
  the first success done (configs.SystemSetup.stop_after_success); mean time per trial is
  over the trials a run did.
"""

from .cli import MARKDOWN, RESULTS, main, write_variant
from .figures import figures
from .markdown import HEADER, markdown
from .rows import SEARCH_ENDS, RunRow, collect, search_end
from .stats import tables, verdict

__all__ = ["HEADER", "MARKDOWN", "RESULTS", "SEARCH_ENDS", "RunRow", "collect", "figures",
           "main", "markdown", "search_end", "tables", "verdict", "write_variant"]
