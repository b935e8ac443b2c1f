# MLflow (pip install mlflow-skinny, or mlflow for its UI): to the tracking server or store in
# MLFLOW_TRACKING_URI, else to mlflow.db in the working directory, shared by the runs started there
# (`mlflow ui --backend-store-uri sqlite:///mlflow.db`). Artifacts: none (checkpoints stay in <run dir>).
mlflow:
  _target_: lightning.pytorch.loggers.MLFlowLogger
  experiment_name: duvio
  run_name: null
  tracking_uri: ${oc.env:MLFLOW_TRACKING_URI,"sqlite:///mlflow.db"}
  log_model: false
