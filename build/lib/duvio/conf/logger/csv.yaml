# Plain CSV metrics in <run dir>/csv/metrics.csv.
csv:
  _target_: lightning.pytorch.loggers.CSVLogger
  name: csv
  version: ""
