# The embedded default: duvio's own synthetic harbor dataset, generated on first use.
defaults:
  - schema
  - _self_

root: ${oc.env:DUVIO_DATA_DIR,data}/synthetic
synthesize_if_missing: true
