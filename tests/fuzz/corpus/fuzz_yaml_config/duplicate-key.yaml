model_file: cr10_model.yaml
model_file: cr10_model.yaml
