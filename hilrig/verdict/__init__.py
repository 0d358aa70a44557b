"""The verdict: the nodes' typed reports and evidence files, the miss attribution, the checks.

Below the nodes, which write the reports and the conductor's checks, and the supervisor,
which merges them: pure rules of typed records, the file reading at their edge. Light on
import on purpose (nothing here): the stall sentinel imports its report from it.
"""
