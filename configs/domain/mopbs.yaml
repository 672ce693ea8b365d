# domain=mopbs: the MOP-BS simulator (erl_sb3.domains.mopbs). configs/train.yaml's defaults are its own.
{}
