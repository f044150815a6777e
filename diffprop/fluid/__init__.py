"""fluid"""
