"""flexarm.analysis"""
