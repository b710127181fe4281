"""flexarm.estimation"""
