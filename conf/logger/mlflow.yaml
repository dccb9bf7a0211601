# logger=mlflow: one MLflow run per job, one experiment per sweep (apfcli/loggers/to_mlflow.py);
# mlflow ui --backend-store-uri sqlite:///outputs/mlflow.db. Needs: pip install 'apf[mlflow]'
mlflow:
  tracking_uri: null        # null: $MLFLOW_TRACKING_URI, else sqlite:///outputs/mlflow.db
  experiment: null          # null: the sweep directory ("apf" for a single run)
  artifact_location: null   # for an experiment apf creates; null: mlartifacts/ beside the sqlite file
  every: 10                 # log the mean of each block of 10 episodes (the SQL store is slow per point)
  per_seed: true            # also each seed's series (jobs of several seeds)
  figures: true             # the run's figures as artifacts
