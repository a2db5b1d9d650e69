"""Everything of ``icpl simulate`` that does I/O: processes, the progress bar, files and figures.

The science it runs is ``study.experiments``; nothing here changes a number, it only schedules the
configurations on processes, reports progress and writes what came back.
"""
