# The real AQUALOC harbor download: pass data.root=/path/to/Harbor_sites_sequences (or its parent).
# Paper setting: one third of each sequence; nothing is generated (schema: duvio.config.DataConfig).
defaults:
  - schema
  - _self_

root: ???
generate: false
fraction: 0.3333333333333333
source:
  _target_: duvio.data.aqualoc.AqualocSource
  site: ${..site}
