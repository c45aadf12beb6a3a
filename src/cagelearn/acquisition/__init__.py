"""Cage acquisition for novel objects (paper Sec. 8.4, Tables 2-3, Figs. 18-21).

A novel object (disks, or an image) is compared with known objects in 360 rotations by a shape
distance (:mod:`~cagelearn.acquisition.distances`), the closest known objects are retrieved
(:mod:`~cagelearn.acquisition.retrieval`) and their best partial cages are turned into the
query's frame (:mod:`~cagelearn.acquisition.transfer`); the trained networks may choose among
them (:mod:`~cagelearn.acquisition.rerank`). :mod:`~cagelearn.acquisition.noise` disturbs query
images, :mod:`~cagelearn.acquisition.photo` reads a photo or mask as a query. See
docs/acquisition.md.
"""
