# domain=mopbs: the MOP-BS simulator (erl_sb3.sim). configs/train.yaml's defaults are its own.
{}
