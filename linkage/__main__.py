from .cli import console

if __name__ == "__main__":  # (not when a spawned process re-imports the main module)
    console()
