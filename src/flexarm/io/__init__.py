"""flexarm.io"""
