"""Hierarchical radiosity (Hanrahan, Salzman and Aupperle 1991): the scene's patches as roots of
element quadtrees (``elements``), links between elements refined by an error oracle (``links``,
kernels in ``link_kernels``), gathering over links with push–pull, iterated refine → solve
(``solve``), and the leaves as a crack-free bake mesh (``mesh``)."""
