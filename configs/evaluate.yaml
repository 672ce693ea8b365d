# Policy evaluation (python -m erl_sb3.evaluate <run dir or zip>).
domain: null      # default: the domain the policy was trained on (mopbs or vmas); another is refused
scenario: null    # default: the scenario the policy was trained on (another of its domain: its own agents and observation)
episodes: 100
seed: 0
device: cpu
output: null      # trajectory PNG; default: <zip name>_eval.png beside the zip
