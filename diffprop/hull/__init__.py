"""hull"""
