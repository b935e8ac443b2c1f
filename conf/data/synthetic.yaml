# The embedded default: the synthetic harbor dataset duvio generates itself (schema: duvio.config.DataConfig).
defaults:
  - schema
  - _self_

root: ${oc.env:DUVIO_DATA_DIR,data}/synthetic
source:
  _target_: duvio.data.aqualoc.AqualocSource
  site: ${..site}
