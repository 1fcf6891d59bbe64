"""The benchmark: runs searchers against seeded worlds and scores them with ground truth
(paper Sec. VII-VIII)."""
