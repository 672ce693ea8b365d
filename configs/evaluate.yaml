# Policy evaluation (python -m erl_sb3.evaluate <run dir or zip>).
scenario: null    # default: the scenario the policy was trained on
episodes: 100
seed: 0
device: cpu
output: null      # trajectory PNG; default: <zip name>_eval.png beside the zip
