"""The dataset generator: shapes -> disks -> configurations -> labels -> verified shards.

Run it with ``python -m data_gen dataset=pc_band n_objects=20 configs_per_object=50 workers=2``.
"""
